# A third arena for generalisation beyond Table 4 (issue 11): an L-shaped hall the robot never
# learns in and no parameter was chosen on (`cnnav compare` runs Table 4's protocol here:
# fixed and learned from the ten `test.headings_deg`, Table 5). An 8 m corridor along the
# bottom and a 4 m arm up the left side, each split by a partition into two rooms, with a
# pillar and a crate. Lengths in metres, angles in degrees CCW; see `cnnav/arena.py`.
#
#   y=7 +-----------+
#       |  3        |
#       |           |                 arm: x 0-3, y 3-7
#   y=5 +------+    |  partition 2 (from the left wall; 1.1 m clear at x 1.85-2.95)
#       |           |
#       |   [crate] +-------------------------+ y=3
#       |                        |            |
#       |     o           H      | partition 1 ends y=1.8 (1.1 m clear above)
#       |  2                     |        1   |
#   y=0 +------------------------+------------+
#      x=0                     x=5.5         x=8
# Target radius 0.4 m, as in the other arenas (see second_arena.yaml).
name: third arena
bounds: {xmin: 0.0, ymin: 0.0, xmax: 8.0, ymax: 7.0}
wall_thickness: 0.1
walls:
  - points: [[0.0, 0.0], [8.0, 0.0], [8.0, 3.0], [3.0, 3.0], [3.0, 7.0], [0.0, 7.0]]
    closed: true                          # the L: corridor below, arm on the left
  - points: [[5.5, 0.0], [5.5, 1.8]]     # partition 1, from the floor
  - points: [[0.0, 5.0], [1.8, 5.0]]     # partition 2, from the left wall
obstacles:
  - {type: circle, x: 2.2, y: 1.5, r: 0.2}                      # a pillar
  - {type: box, x: 1.4, y: 3.6, w: 0.6, h: 0.4, angle_deg: 15}  # a crate at the corner
targets:
  - {id: 1, x: 7.0, y: 0.8, radius: 0.4}    # behind partition 1
  - {id: 2, x: 0.8, y: 0.8, radius: 0.4}    # the corridor's far end
  - {id: 3, x: 0.8, y: 6.2, radius: 0.4}    # behind partition 2, top of the arm
starts:
  H: {x: 4.5, y: 1.0, theta_deg: 90.0}
start: H
sequence: [1, 2, 3]
labels:
  - {text: partition 1, x: 6.3, y: 2.1}
  - {text: partition 2, x: 0.9, y: 5.3}
