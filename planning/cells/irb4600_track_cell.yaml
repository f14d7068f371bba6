# Workcell 'irb4600_track_cell' (drake_masonry Workcell schema).
# Units: metres, seconds; angles in degrees (rpy_deg, *_deg).
# process [s] (assumed until fitted from a log: drake-masonry cycle LOG --plan PLAN --fit):
# - command_overhead: exact-stop settling + controller round trip per motion command; 0.10 s UR
#   (500 Hz loop: 2 ms), 0.15 s ABB fine point; settling dominates.
# - worker: shifted lognormal {mean, sigma, min}; means as planned before (25 s, 3 s), sigma 20 %
#   and 33 % of them, min the fastest plausible (15 s to butter a bed, 1.5 s to confirm).
name: irb4600_track_cell
robot:
  model: irb4600
  opw: null
  X_WB:
    xyz: [0.45, -1.3, 0.5]
    rpy_deg: [0.0, 0.0, 90.0]
  pedestal_height: 0.5
  pedestal_size_xy: [0.6, 0.6, 0.0]
  home_deg: [0.0, -40.0, 0.0, 0.0, 90.0, 0.0]
  velocity_scale: 1.0
  acceleration_scale: 1.0
  velocity_limits_deg: null
  acceleration_limits_deg: null
  jerk_limits_deg: null
tool:
  X_FT:
    xyz: [0.0, 0.0, 0.22]
    rpy_deg: [0.0, 0.0, 0.0]
  X_OT:
    xyz: [0.0, 0.0, -0.025]
    rpy_deg: [180.0, 0.0, 0.0]
  gripper:
    housing_size: [0.12, 0.16, 0.12]
    X_TH:
      xyz: [0.0, 0.0, -0.16]
      rpy_deg: [0.0, 0.0, 0.0]
    finger_size: [0.06, 0.012, 0.12]
    finger_tip_z: 0.02
    opening_clearance: 0.008
    grip_width: 0.092
    mass: 2.5
    p_FCm: [0.0, 0.0, 0.08]
  projector:
    width_px: 1280
    height_px: 720
    fov_x_deg: 42.0
    fov_y_deg: 24.5
    X_TP:
      xyz: [0.0, -0.12, -0.12]
      rpy_deg: [0.0, 0.0, 0.0]
    standoff: 0.35
    image_margin: 0.05
  projector_body_size: [0.05, 0.04, 0.06]
  laser:
    X_TS:
      xyz: [0.0, 0.11, -0.1]
      rpy_deg: [0.0, 0.0, 0.0]
    range_min: 0.05
    range_max: 0.35
    noise_sigma: 5.0e-05
    rate_hz: 1000.0
    dropout_prob: 0.0
    working_distance: 0.15
    scan_speed: 0.2
    pass_spacing: 0.02
    scan_margin: 0.03
    data_collection_time: 0.5
  laser_body_size: [0.03, 0.05, 0.05]
pickup_platform:
  X_WC:
    xyz: [-0.6, -1.0, 0.3]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [0.5, 0.5, 0.6]
pickup_X_WO:
  xyz: [-0.6, -1.0, 0.657]
  rpy_deg: [0.0, 0.0, 0.0]
pickup_long:
  min_length: 0.2
  X_WO:
    xyz: [-0.6, -1.0, 0.657]
    rpy_deg: [0.0, 0.0, 90.0]
construction_platform:
  X_WC:
    xyz: [5.2, 0.05, 0.2]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [10.8, 0.5, 0.4]
safety_zone:
  X_WC:
    xyz: [5.2, 1.5, 1.0]
    rpy_deg: [0.0, 0.0, 0.0]
  size: [10.8, 1.5, 2.0]
  name: safety_zone
motion: {tcp_speed_max: 0.25, tcp_speed_target: 0.24, clearance_margin: 0.005, place_clearance: 0.0005,
  approach_distance: 0.05, transit_clearance: 0.1, max_sample_displacement: 0.002}
process:
  adhesive_application: {mean: 25.0, sigma: 5.0, min: 15.0}
  operator_confirmation: {mean: 3.0, sigma: 1.0, min: 1.5}
  command_overhead: 0.15
  grip_time: 0.5
  release_time: 0.5
  projector_switch_time: 0.2
io:
  grip_signal: {name: do_gripper_close, index: null}
  projector_signal: {name: do_projector_on, index: null}
  laser_log_signal: {name: do_laser_log, index: null}
  confirm_input: {name: di_operator_confirm, index: null}
  grip_confirmed_input: {name: di_gripper_closed, index: null}
  released_input: {name: di_gripper_open, index: null}
  safety_zone_clear_input: {name: di_safety_zone_clear, index: null}
  gripper_timeout: 2.0
  confirmation: input
payload: {tool_inertia: null, ur_payload_command: set_target_payload}
seed: 0
track:
  axis: [1.0, 0.0, 0.0]
  travel: [-0.5, 10.0]
  max_speed: 0.5
  max_acceleration: 0.5
  settle_time: 1.0
  relocation_time: null
  station_step: 0.1
  reach_margin: 0.5
