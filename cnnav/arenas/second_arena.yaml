# A second arena for the generalisation statistics (paper §4.3, Fig. 9, Table 4: ten runs from
# different initial headings): one 6 x 5 m hall split by two partitions into an S-shaped route,
# with a pillar and a crate. The robot learns in three_rooms and is tested here.
#
#   y=5 +-------------------+---------------+
#       |                   |            2  |
#       |          o        |   [crate]     |
#       |  |                |               |
#       |  |                                |
#       |  | partition 1         partition 2 ends y=2.0
#       |H |  1                          3  |
#   y=0 +--+--------------------------------+
#      x=0 x=2.0          x=4.0            x=6
# Target radius 0.4 m: the paper gives none. With 0.3 m the paper's fixed policy
# (K_p = 0.2 on a phase-proportional phonotaxis, 0.25 m steps: a turning circle of ~0.8 m)
# orbits a target forever instead of reaching it; measured with `cnnav test --policy fixed`
# in second_arena from headings 0/90/180: 0.3 m -> 3 of 3 unfinished after 2,000 actions,
# 0.4 m -> 77 and 160 actions (paper's Table 4 fixed: 170 +- 9) and 1 unfinished.
name: second arena
bounds: {xmin: 0.0, ymin: 0.0, xmax: 6.0, ymax: 5.0}
wall_thickness: 0.1
walls:
  - points: [[0.0, 0.0], [6.0, 0.0], [6.0, 5.0], [0.0, 5.0]]
    closed: true
  - points: [[2.0, 0.0], [2.0, 3.0]]    # partition 1, from the floor; 1.9 m gap above
  - points: [[4.0, 5.0], [4.0, 2.0]]    # partition 2, from the ceiling; 1.9 m gap below
obstacles:
  - {type: circle, x: 3.0, y: 3.3, r: 0.2}
  - {type: box, x: 5.0, y: 2.8, w: 0.4, h: 0.6}
targets:
  - {id: 1, x: 3.0, y: 0.8, radius: 0.4}
  - {id: 2, x: 5.2, y: 4.2, radius: 0.4}
  - {id: 3, x: 5.2, y: 0.8, radius: 0.4}
starts:
  H: {x: 1.0, y: 1.0, theta_deg: 90.0}
start: H
sequence: [1, 2, 3]
labels:
  - {text: partition 1, x: 2.6, y: 2.0}
  - {text: partition 2, x: 3.4, y: 4.4}
