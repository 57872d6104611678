"""Jobs: what a CLI command does, as a library function (run directory, compute, write)."""
