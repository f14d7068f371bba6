# Wall design 'running_bond_halves' (drake_masonry WallDesign schema).
# Units: metres; rpy_deg in degrees. X_WO = top-face centre of each brick.
# Running bond with half bats closing the odd courses, 7 courses of 3 bricks (odd: 2 + 2 halves), brick 194 x 92 x 57 mm, half bat 95.5 mm long, gap 3.0 mm, adhesive 0.8 mm.
name: running_bond_halves
description: 'Running bond with half bats closing the odd courses, 7 courses of 3 bricks (odd: 2 + 2 halves),
  brick 194 x 92 x 57 mm, half bat 95.5 mm long, gap 3.0 mm, adhesive 0.8 mm.'
platform_z: 0.4
gap: 0.003
adhesive: 0.0008
alignment:
  face:
    point: [0.0, 0.0, 0.4]
    normal: [0.0, -1.0, 0.0]
  start:
    point: [0.0, 0.0, 0.4]
    normal: [-1.0, 0.0, 0.0]
  end:
    point: [0.588, 0.0, 0.4]
    normal: [1.0, 0.0, 0.0]
bricks:
- id: c0b0
  course: 0
  order: 0
  X_WO:
    xyz: [0.097, 0.046, 0.45780000000000004]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c0b1
  course: 0
  order: 1
  X_WO:
    xyz: [0.29400000000000004, 0.046, 0.45780000000000004]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c0b2
  course: 0
  order: 2
  X_WO:
    xyz: [0.491, 0.046, 0.45780000000000004]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c1b0
  course: 1
  order: 3
  X_WO:
    xyz: [0.04775, 0.046, 0.5156000000000001]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.0955, 0.092, 0.057]
- id: c1b1
  course: 1
  order: 4
  X_WO:
    xyz: [0.1955, 0.046, 0.5156000000000001]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c1b2
  course: 1
  order: 5
  X_WO:
    xyz: [0.39249999999999996, 0.046, 0.5156000000000001]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c1b3
  course: 1
  order: 6
  X_WO:
    xyz: [0.54025, 0.046, 0.5156000000000001]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.0955, 0.092, 0.057]
- id: c2b0
  course: 2
  order: 7
  X_WO:
    xyz: [0.097, 0.046, 0.5734]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c2b1
  course: 2
  order: 8
  X_WO:
    xyz: [0.29400000000000004, 0.046, 0.5734]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c2b2
  course: 2
  order: 9
  X_WO:
    xyz: [0.491, 0.046, 0.5734]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c3b0
  course: 3
  order: 10
  X_WO:
    xyz: [0.04775, 0.046, 0.6312]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.0955, 0.092, 0.057]
- id: c3b1
  course: 3
  order: 11
  X_WO:
    xyz: [0.1955, 0.046, 0.6312]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c3b2
  course: 3
  order: 12
  X_WO:
    xyz: [0.39249999999999996, 0.046, 0.6312]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c3b3
  course: 3
  order: 13
  X_WO:
    xyz: [0.54025, 0.046, 0.6312]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.0955, 0.092, 0.057]
- id: c4b0
  course: 4
  order: 14
  X_WO:
    xyz: [0.097, 0.046, 0.6890000000000001]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c4b1
  course: 4
  order: 15
  X_WO:
    xyz: [0.29400000000000004, 0.046, 0.6890000000000001]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c4b2
  course: 4
  order: 16
  X_WO:
    xyz: [0.491, 0.046, 0.6890000000000001]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c5b0
  course: 5
  order: 17
  X_WO:
    xyz: [0.04775, 0.046, 0.7468]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.0955, 0.092, 0.057]
- id: c5b1
  course: 5
  order: 18
  X_WO:
    xyz: [0.1955, 0.046, 0.7468]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c5b2
  course: 5
  order: 19
  X_WO:
    xyz: [0.39249999999999996, 0.046, 0.7468]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c5b3
  course: 5
  order: 20
  X_WO:
    xyz: [0.54025, 0.046, 0.7468]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.0955, 0.092, 0.057]
- id: c6b0
  course: 6
  order: 21
  X_WO:
    xyz: [0.097, 0.046, 0.8046]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c6b1
  course: 6
  order: 22
  X_WO:
    xyz: [0.29400000000000004, 0.046, 0.8046]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c6b2
  course: 6
  order: 23
  X_WO:
    xyz: [0.491, 0.046, 0.8046]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
