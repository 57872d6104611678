"""Recorders: what the phase loop hands its StepRecords to (logs, curves). Model code never imports these."""
