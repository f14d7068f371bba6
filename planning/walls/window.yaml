# Wall design 'window' (drake_masonry WallDesign schema).
# Units: metres; rpy_deg in degrees. X_WO = top-face centre of each brick.
# Running bond, 6 courses, leg A 0.785 m, brick 194 x 92 x 57 mm, gap 3.0 mm, adhesive 0.8 mm; 1 opening(s) with lintels.
name: window
description: Running bond, 6 courses, leg A 0.785 m, brick 194 x 92 x 57 mm, gap 3.0 mm, adhesive 0.8
  mm; 1 opening(s) with lintels.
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
    point: [0.785, 0.0, 0.4]
    normal: [1.0, 0.0, 0.0]
bricks:
- id: c0a0
  course: 0
  order: 0
  X_WO:
    xyz: [0.097, 0.046, 0.45780000000000004]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c0a1
  course: 0
  order: 1
  X_WO:
    xyz: [0.29400000000000004, 0.046, 0.45780000000000004]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c0a2
  course: 0
  order: 2
  X_WO:
    xyz: [0.49100000000000005, 0.046, 0.45780000000000004]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c0a3
  course: 0
  order: 3
  X_WO:
    xyz: [0.688, 0.046, 0.45780000000000004]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c1a0
  course: 1
  order: 4
  X_WO:
    xyz: [0.04775, 0.046, 0.5156000000000001]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.0955, 0.092, 0.057]
- id: c1a1
  course: 1
  order: 5
  X_WO:
    xyz: [0.1955, 0.046, 0.5156000000000001]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c1a2
  course: 1
  order: 6
  X_WO:
    xyz: [0.39249999999999996, 0.046, 0.5156000000000001]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c1a3
  course: 1
  order: 7
  X_WO:
    xyz: [0.5895, 0.046, 0.5156000000000001]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c1a4
  course: 1
  order: 8
  X_WO:
    xyz: [0.73725, 0.046, 0.5156000000000001]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.0955, 0.092, 0.057]
- id: c2a0
  course: 2
  order: 9
  X_WO:
    xyz: [0.097, 0.046, 0.5734]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c2a1
  course: 2
  order: 10
  X_WO:
    xyz: [0.24400000000000002, 0.046, 0.5734]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.094, 0.092, 0.057]
- id: c2a2
  course: 2
  order: 11
  X_WO:
    xyz: [0.5910000000000001, 0.046, 0.5734]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c2a3
  course: 2
  order: 12
  X_WO:
    xyz: [0.738, 0.046, 0.5734]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.094, 0.092, 0.057]
- id: c3a0
  course: 3
  order: 13
  X_WO:
    xyz: [0.04775, 0.046, 0.6312]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.0955, 0.092, 0.057]
- id: c3a1
  course: 3
  order: 14
  X_WO:
    xyz: [0.19475000000000003, 0.046, 0.6312]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.1925, 0.092, 0.057]
- id: c3a2
  course: 3
  order: 15
  X_WO:
    xyz: [0.5417500000000001, 0.046, 0.6312]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.0955, 0.092, 0.057]
- id: c3a3
  course: 3
  order: 16
  X_WO:
    xyz: [0.68875, 0.046, 0.6312]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.1925, 0.092, 0.057]
- id: c4a0
  course: 4
  order: 17
  X_WO:
    xyz: [0.09550000000000002, 0.046, 0.6890000000000001]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.191, 0.092, 0.057]
- id: c4a1
  course: 4
  order: 18
  X_WO:
    xyz: [0.6895, 0.046, 0.6890000000000001]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.191, 0.092, 0.057]
- id: c4lintel0
  course: 4
  order: 19
  X_WO:
    xyz: [0.39250000000000007, 0.046, 0.6890000000000001]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.397, 0.092, 0.057]
- id: c5a0
  course: 5
  order: 20
  X_WO:
    xyz: [0.04775, 0.046, 0.7468]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.0955, 0.092, 0.057]
- id: c5a1
  course: 5
  order: 21
  X_WO:
    xyz: [0.1955, 0.046, 0.7468]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c5a2
  course: 5
  order: 22
  X_WO:
    xyz: [0.39249999999999996, 0.046, 0.7468]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c5a3
  course: 5
  order: 23
  X_WO:
    xyz: [0.5895, 0.046, 0.7468]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c5a4
  course: 5
  order: 24
  X_WO:
    xyz: [0.73725, 0.046, 0.7468]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.0955, 0.092, 0.057]
