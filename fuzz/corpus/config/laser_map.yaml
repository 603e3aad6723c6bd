resolution: 0.05
max_range: null
use_odometry: true
margin: 1.0
odometry:
  icp:
    method: point_to_line
    max_correspondence_distance: 0.5
    trim_fraction: 0.9
    max_iterations: 50
    tolerance_translation: 0.0001
    tolerance_rotation: 0.0001
    min_inlier_ratio: 0.3
    min_inliers: 10
    max_rmse: null
    min_degeneracy: 0.01
    normal_neighbors: 8
  mode: scan_to_map
  max_range: null
  min_range: 0.05
  local_map_keyframes: 10
  keyframe_distance: 0.25
  keyframe_angle: 0.17453292519943295
  map_voxel: 0.05
  max_correction_translation: 1.0
  max_correction_rotation: 0.5
  reset_after_failures: 3
sensor_model:
  prob_hit: 0.7
  prob_miss: 0.4
  clamp_min: 0.1192
  clamp_max: 0.971
  clear_no_return: false
  min_range: 0.0
