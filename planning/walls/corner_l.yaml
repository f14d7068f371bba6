# Wall design 'corner_l' (drake_masonry WallDesign schema).
# Units: metres; rpy_deg in degrees. X_WO = top-face centre of each brick.
# Running bond, 5 courses, leg A 0.488 m, brick 194 x 92 x 57 mm, gap 3.0 mm, adhesive 0.8 mm; L corner, leg B 0.289 m.
name: corner_l
description: Running bond, 5 courses, leg A 0.488 m, brick 194 x 92 x 57 mm, gap 3.0 mm, adhesive 0.8
  mm; L corner, leg B 0.289 m.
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
    point: [0.488, 0.0, 0.4]
    normal: [1.0, 0.0, 0.0]
bricks:
- id: c0a0
  course: 0
  order: 0
  X_WO:
    xyz: [0.046999999999999986, 0.046, 0.45780000000000004]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.094, 0.092, 0.057]
- id: c0a1
  course: 0
  order: 1
  X_WO:
    xyz: [0.19399999999999998, 0.046, 0.45780000000000004]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c0a2
  course: 0
  order: 2
  X_WO:
    xyz: [0.391, 0.046, 0.45780000000000004]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c0b0
  course: 0
  order: 3
  X_WO:
    xyz: [0.442, 0.192, 0.45780000000000004]
    rpy_deg: [0.0, 0.0, 90.0]
  size: [0.194, 0.092, 0.057]
- id: c1b0
  course: 1
  order: 4
  X_WO:
    xyz: [0.442, 0.097, 0.5156000000000001]
    rpy_deg: [0.0, 0.0, 90.0]
  size: [0.194, 0.092, 0.057]
- id: c1b1
  course: 1
  order: 5
  X_WO:
    xyz: [0.442, 0.24300000000000002, 0.5156000000000001]
    rpy_deg: [0.0, 0.0, 90.0]
  size: [0.092, 0.092, 0.057]
- id: c1a0
  course: 1
  order: 6
  X_WO:
    xyz: [0.04825, 0.046, 0.5156000000000001]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.0965, 0.092, 0.057]
- id: c1a1
  course: 1
  order: 7
  X_WO:
    xyz: [0.14775, 0.046, 0.5156000000000001]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.0965, 0.092, 0.057]
- id: c1a2
  course: 1
  order: 8
  X_WO:
    xyz: [0.29600000000000004, 0.046, 0.5156000000000001]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c2a0
  course: 2
  order: 9
  X_WO:
    xyz: [0.046999999999999986, 0.046, 0.5734]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.094, 0.092, 0.057]
- id: c2a1
  course: 2
  order: 10
  X_WO:
    xyz: [0.19399999999999998, 0.046, 0.5734]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c2a2
  course: 2
  order: 11
  X_WO:
    xyz: [0.391, 0.046, 0.5734]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c2b0
  course: 2
  order: 12
  X_WO:
    xyz: [0.442, 0.192, 0.5734]
    rpy_deg: [0.0, 0.0, 90.0]
  size: [0.194, 0.092, 0.057]
- id: c3b0
  course: 3
  order: 13
  X_WO:
    xyz: [0.442, 0.097, 0.6312]
    rpy_deg: [0.0, 0.0, 90.0]
  size: [0.194, 0.092, 0.057]
- id: c3b1
  course: 3
  order: 14
  X_WO:
    xyz: [0.442, 0.24300000000000002, 0.6312]
    rpy_deg: [0.0, 0.0, 90.0]
  size: [0.092, 0.092, 0.057]
- id: c3a0
  course: 3
  order: 15
  X_WO:
    xyz: [0.04825, 0.046, 0.6312]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.0965, 0.092, 0.057]
- id: c3a1
  course: 3
  order: 16
  X_WO:
    xyz: [0.14775, 0.046, 0.6312]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.0965, 0.092, 0.057]
- id: c3a2
  course: 3
  order: 17
  X_WO:
    xyz: [0.29600000000000004, 0.046, 0.6312]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c4a0
  course: 4
  order: 18
  X_WO:
    xyz: [0.046999999999999986, 0.046, 0.6890000000000001]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.094, 0.092, 0.057]
- id: c4a1
  course: 4
  order: 19
  X_WO:
    xyz: [0.19399999999999998, 0.046, 0.6890000000000001]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c4a2
  course: 4
  order: 20
  X_WO:
    xyz: [0.391, 0.046, 0.6890000000000001]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.194, 0.092, 0.057]
- id: c4b0
  course: 4
  order: 21
  X_WO:
    xyz: [0.442, 0.192, 0.6890000000000001]
    rpy_deg: [0.0, 0.0, 90.0]
  size: [0.194, 0.092, 0.057]
