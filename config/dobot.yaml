# Parameters of the Magician driver: ros2 run pointing_teach dobot --ros-args --params-file dobot.yaml
# Lengths are millimetres and angles degrees in the robot frame (magician_base), as the arm speaks
# them; the names carry the unit. Topics use metres and radians.
dobot:
  ros__parameters:
    port: /dev/ttyUSB0          # CP210x/CH340; CH9102 boards show up as /dev/ttyACM0
    baudrate: 115200
    tool: suction_cup           # suction_cup, gripper or none
    tool_offset_mm: 59.7        # xBias of the suction cup and the gripper
    velocity_mm_s: 100.0
    acceleration_mm_s2: 100.0
    joint_velocity_deg_s: 100.0
    joint_acceleration_deg_s2: 100.0
    velocity_ratio_percent: 100.0
    acceleration_ratio_percent: 100.0
    travel_z_mm: 80.0           # safe travel height: JUMPs stay at or below it, picks lift to it
    jump_height_mm: 20.0
    pick_z_mm: -40.0            # tool tip height when picking (Dobot's vision demo: -40)
    place_z_mm: -30.0
    drop_pose_mm: [150.0, 150.0, 0.0]       # x, y (mm), r (deg) at place_z_mm
    home_pose_mm: [200.0, 0.0, 50.0, 0.0]   # x, y, z (mm), r (deg): end of homing, return pose
    home_on_start: false        # true after a power-up: homing takes up to 30 s
    z_min_mm: -100.0            # the table: nothing moves below it
    z_max_mm: 170.0
    vacuum_ms: 300
    target_max_age_s: 5.0       # older object_position messages are refused as stale
    publish_rate_hz: 10.0
    reconnect_period_s: 2.0
    reply_timeout_s: 1.0
