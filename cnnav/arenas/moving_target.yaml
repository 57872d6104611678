# Moving-target scenario (paper §4.3, Fig. 10): the robot (0.25 m per action) chases one target
# that steps 0.18-0.40 m after every action along a clockwise loop around a central block.
# Robot and target start 2.6 m apart, the target within the sensor's 3 m range.
# Target radius 0.4 m: the paper gives none. With 0.3 m the paper's fixed policy
# (K_p = 0.2 on a phase-proportional phonotaxis, 0.25 m steps: a turning circle of ~0.8 m)
# orbits a target forever instead of reaching it; measured with `cnnav test --policy fixed`
# in second_arena from headings 0/90/180: 0.3 m -> 3 of 3 unfinished after 2,000 actions,
# 0.4 m -> 77 and 160 actions (paper's Table 4 fixed: 170 +- 9) and 1 unfinished.
name: moving target
bounds: {xmin: 0.0, ymin: 0.0, xmax: 6.0, ymax: 4.5}
wall_thickness: 0.1
walls:
  - points: [[0.0, 0.0], [6.0, 0.0], [6.0, 4.5], [0.0, 4.5]]
    closed: true
obstacles:
  - {type: box, x: 3.0, y: 2.25, w: 1.6, h: 0.8}
  - {type: circle, x: 5.45, y: 2.25, r: 0.15}
targets:
  - {id: 1, x: 4.8, y: 3.6, radius: 0.4}
starts:
  H: {x: 2.2, y: 3.6, theta_deg: 0.0}
start: H
sequence: [1]
moving:
  step_min_m: 0.18
  step_max_m: 0.40
  path: [[4.8, 0.9], [1.2, 0.9], [1.2, 3.6], [4.8, 3.6]]   # from its start, clockwise
  loop: true
