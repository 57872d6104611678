"""The control architecture of the paper's Fig. 1, and nothing else.

``stimuli`` (scaling, SPEC §2) -> ``sensing`` (sensing neurons, §3) -> ``rdcnn`` (the
perceptual core, Eq. 1, §4) -> ``selection`` (pattern vector and motor map, §5) ->
``behaviours`` (optomotor, avoidance, phonotaxis, §6) -> ``reward`` (motivation, §7);
``controller`` ties them into perceive -> select -> act -> learn, ``policies`` are the ways
of weighting the behaviours, and ``basins`` maps the RD-CNN's basins of attraction (Fig. 3).

No module here imports recording, drawing, jobs, the CLI or a robot implementation: the
model sees the world only through :mod:`cnnav.robot.interface`.
"""
