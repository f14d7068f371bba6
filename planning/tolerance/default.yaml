# Tolerance study (drake_masonry.spec.tolerance.ToleranceConfig schema).
# Units: metres [m] unless a field says otherwise; angles in degrees (*_deg); forces in
# newtons [N]; brick dimension deviations in millimetres (*_mm).
# Every default names its source: a standard and clause, a datasheet, or "assumed" with why.
# The error budget (source, σ or range, systematic or random, per trial or per brick) is the
# table in docs/tolerance.md.
seed: 0                      # seed of every random draw of the study
trials: 100                  # Monte Carlo trials
modes: [open-loop, adaptive]
sensor: model                # model (calibrated Gaussian estimate errors, fast) | raycast
recheck: descent             # descent (sweep of the corrected place + predicted push) | full | none
vertical: support            # z_top_measured: highest measured top point under the brick | course mean
lateral: start               # along the course: start (design gaps from the start plane) | edges (both ends aligned, gaps distributed)
stop_at_first_collision: true
brick_dimensions:
  # The shipped walls use the US modular clay brick (7 5/8 x 3 5/8 x 2 1/4 in): ASTM C216
  # (facing brick), table of permissible variations in dimensions, grade FBS: +-1/4, +-1/8,
  # +-3/32 in. Per brick, random; the variation read as 3 sigma (assumed: a kiln process
  # that meets the limit). For metric bricks use en771 (EN 771-1 clause 5.2.1: mean
  # tolerance categories T1/T2, range categories R1/R2).
  source: astm_c216          # astm_c216 | en771 | normal | measured
  grade: FBS                 # astm_c216: FBS (standard) | FBX (select, tighter)
  category: T2               # en771 mean tolerance: T1 +-0.40*sqrt(d) mm (min 3), T2 +-0.25*sqrt(d) mm (min 2)
  spread: R2                 # en771 within-batch range: sigma = R*sqrt(d)/3.08 mm (R1 0.6, R2 0.3) | none
  mean_mm: [0.0, 0.0, 0.0]   # normal only: mean deviation [mm] (length, width, height)
  sigma_mm: [1.0, 1.0, 0.5]  # normal only: sigma [mm]
  measured_mm: []            # measured only: [[length, width, height], ...] [mm]
  measured_file: null        # measured only: CSV length,width,height [mm] (relative to this file)
pickup_scatter:
  # Bricks placed by hand on the pickup platform against a corner stop (the pickup fixture):
  # assumed sigma 2 mm / 0.5 deg, per brick, random (no datasheet; a hand-loaded fixture
  # with a few mm of play). It is the scatter the laser scan of each brick removes.
  sigma_xy: 0.002            # [m] per axis
  sigma_yaw_deg: 0.5         # [deg]
adhesive:
  # Thin-layer mortar, EN 998-2 class T (designed masonry mortar, maximum aggregate 2 mm),
  # laid in thin-layer joints of 0.5-3 mm (EN 1996-1-1, 8.1.5). The plan assumes the
  # wall's 0.8 mm bed.
  mean: 0.0008               # [m] applied bed thickness mean = the wall's design bed
  sigma: 0.0001              # [m] per brick, random: assumed for a metered application (no standard figure)
  min_thickness: 0.0003      # [m] the bed squeezes no thinner: assumed, the largest filler grains of a fine thin-bed mortar (EN 998-2 allows up to 2 mm)
  drop_tolerance: 0.0002     # [m] a release higher than this above the bed is recorded as a drop (reporting threshold, assumed)
contact:
  # Pushing a brick onto hard contact: the grip slips at 2 * friction * grip_force.
  force_limit: 150.0         # [N] UR10e protective stop: the safety configuration's configurable TCP force limit (set here to 150 N)
  grip_force: 80.0           # [N] assumed parallel-gripper closing force for a 2 kg brick (datasheets of 2-finger grippers: 20-235 N adjustable)
  friction: 0.5              # [-] assumed rubber pad on fired clay
  max_slip: 0.001            # [m] assumed: a brick slid further in the grip counts as a failed release
grasp_slip:                  # brick in the gripper between grasp and release (brick frame O), per brick, random
  sigma_xy: 0.0002           # [m] assumed: pads seating on a rough clay face
  sigma_z: 0.0001            # [m] assumed
  sigma_yaw_deg: 0.05        # [deg] assumed
placement_error:             # robot execution error of the release TCP, per brick, random
  # UR10e datasheet pose repeatability +-0.05 mm (ISO 9283), read as ~1.7 sigma -> 0.03 mm.
  # Absolute accuracy (pose-dependent, systematic per pose) is not modelled separately: the
  # adaptive loop measures with the same arm, so it cancels to first order (see the note).
  sigma_xy: 3.0e-05          # [m]
  sigma_z: 3.0e-05           # [m]
  sigma_yaw_deg: 0.005       # [deg] assumed from the same repeatability over the 0.1 m gripper
laser_noise_sigma: null      # raycast only: range noise [m]; null = the cell's laser (0.05 mm)
measurement:                 # sensor: model - sigma of the estimate errors (calibrated by ray casting, docs/tolerance.md)
  position_sigma: 1.5e-05    # [m] brick centre per axis
  yaw_sigma_deg: 0.008       # [deg]
  size_sigma: 3.3e-05        # [m] length and width
  top_sigma: 1.0e-06         # [m] brick top height (the height is top - platform)
  course_top_sigma: 2.0e-06  # [m] per-brick course-top height
