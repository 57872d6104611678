# The learning and P0-P3 test arena (paper §4.1, Fig. 6): about 7.5 x 4.5 m, three rooms joined
# by doors, six targets. The paper's map is not published; this is cnnav's own of that size and
# shape. Lengths in metres, angles in degrees CCW; see `cnnav/arena.py` for the format.
#
#   y=4.5 +--------------+---------------------------+
#         |  1           |          2             5  |
#         |            door B        o               |   room 2: x 3.0-7.5, y 2.3-4.5
#         |   room 1     |                           |
#         |   +----+     +--------------+ door C +---+   (wall y = 2.3, door x 5.3-6.4)
#         |   |box |     |                           |
#         |   +----+   door A    6        [box]      |   room 3: x 3.0-7.5, y 0-2.3
#         |  4     H     |                        3  |
#   y=0   +--------------+---------------------------+
#        x=0           x=3.0                        x=7.5
#
# Doors are 1.1 m clear (wall ends are round caps of radius thickness/2); the P3-AT is 0.505 m
# wide and 0.626 m long.
# Target radius 0.4 m: the paper gives none. With 0.3 m the paper's fixed policy
# (K_p = 0.2 on a phase-proportional phonotaxis, 0.25 m steps: a turning circle of ~0.8 m)
# orbits a target forever instead of reaching it; measured with `cnnav test --policy fixed`
# in second_arena from headings 0/90/180: 0.3 m -> 3 of 3 unfinished after 2,000 actions,
# 0.4 m -> 77 and 160 actions (paper's Table 4 fixed: 170 +- 9) and 1 unfinished.
name: three rooms
bounds: {xmin: 0.0, ymin: 0.0, xmax: 7.5, ymax: 4.5}
wall_thickness: 0.1
walls:
  - points: [[0.0, 0.0], [7.5, 0.0], [7.5, 4.5], [0.0, 4.5]]   # outer walls
    closed: true
  # x = 3.0 between room 1 and rooms 2/3: door A (y 0.7-1.8) to room 3, door B (y 3.0-4.1) to room 2
  - points: [[3.0, 0.0], [3.0, 0.65]]
  - points: [[3.0, 1.85], [3.0, 2.95]]
  - points: [[3.0, 4.15], [3.0, 4.5]]
  # y = 2.3 between room 2 and room 3: door C (x 5.3-6.4)
  - points: [[3.0, 2.3], [5.25, 2.3]]
  - points: [[6.45, 2.3], [7.5, 2.3]]
obstacles:
  - {type: box, x: 1.2, y: 2.3, w: 0.8, h: 0.5}          # a table in room 1
  - {type: circle, x: 5.6, y: 3.5, r: 0.15}              # a pillar in room 2
  - {type: box, x: 5.4, y: 1.0, w: 0.5, h: 0.5, angle_deg: 20}   # a crate in room 3
targets:
  - {id: 1, x: 0.7, y: 3.8, radius: 0.4}    # room 1, top left
  - {id: 2, x: 4.5, y: 3.7, radius: 0.4}    # room 2, left
  - {id: 3, x: 6.8, y: 0.8, radius: 0.4}    # room 3, right
  - {id: 4, x: 0.7, y: 0.7, radius: 0.4}    # room 1, bottom left
  - {id: 5, x: 6.9, y: 3.8, radius: 0.4}    # room 2, right
  - {id: 6, x: 4.1, y: 1.5, radius: 0.4}    # room 3, left
starts:
  H: {x: 2.2, y: 1.2, theta_deg: 90.0}
start: H
sequence: [1, 2, 3, 4, 5, 6]   # P0; the test phase's P0-P3 come from the experiment config
labels:
  - {text: room 1, x: 1.9, y: 3.3}
  - {text: room 2, x: 5.25, y: 4.15}
  - {text: room 3, x: 5.25, y: 0.3}
