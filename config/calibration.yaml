# Parameters of the calibration node: ros2 run pointing_teach calibration --ros-args --params-file calibration.yaml
# Lengths in mm and angles in degrees in magician_base; object_position is published in metres.
calibration:
  ros__parameters:
    board_inner_corners: [9, 6]     # one count odd, the other even: that fixes the orientation
    square_mm: 20.0
    board_origin_mm: [280.0, -80.0] # robot x, y of the board origin (see docs/calibration.md)
    board_yaw_deg: 90.0             # robot +x to board +X, counter-clockwise seen from above
    point_pairs_file: ''            # YAML of >= 4 manual pixel/robot pairs, used instead if set
    calibration_file: ''            # empty: $ROS_HOME/pointing_teach/calibration.yaml
    max_rms_mm: 2.0                 # a worse fit is refused; the previous calibration stays
    table_z_mm: -40.0               # z of object_position: the table in magician_base
    max_image_age_s: 2.0
    # Intrinsics (calibration/add_view, calibration/calibrate_camera):
    camera_name: camera             # camera_name in the YAML, ${NAME} below
    camera_info_file: ${ROS_HOME}/camera_info/${NAME}.yaml  # the camera node's camera_info_url reads it
    use_camera_info: true           # no own intrinsics yet: use the camera_info topic's
    min_views: 8                    # calibrate_camera needs at least this many board views
    view_min_change_px: 20.0        # a view this close to an earlier one is refused
    max_reprojection_px: 1.0        # a worse intrinsics fit is refused
