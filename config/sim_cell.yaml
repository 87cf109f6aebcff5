# Parameters of the simulated cell: ros2 run pointing_teach sim_cell --ros-args --params-file sim_cell.yaml
sim_cell:
  ros__parameters:
    world: ideal                    # 'realistic': a tilted wide-angle webcam, objects at any yaw, drifting light
    fps: 0.0                        # 0: the world's rate (ideal 10 Hz, realistic 30 Hz)
    frame_id: camera_optical
    seed: 0
    split: test                     # emoji held out from training; 'train' for seen ones
    noise_sigma: 2.0
    emulator_link: ''               # empty: $ROS_HOME/pointing_teach/sim_magician
    emulator_time_scale: 1.0        # 1.0 real time, 0.1 ten times faster
    # The realistic world only (world: realistic):
    image_width: 640
    image_height: 480
    camera_height_mm: 350.0         # above the table where the optical axis meets it
    camera_tilt_deg: 30.0           # off vertical
    camera_fov_deg: 65.0            # the pinhole's horizontal field of view
    camera_centre_mm: [250.0, 0.0]  # robot x, y the optical axis meets
    lens_distortion: [-0.3, 0.1, 0.001, -0.0015, 0.0]  # plumb_bob k1, k2, p1, p2, k3
    object_size_mm: [25.0, 40.0]    # the objects' longer side
    exposure_drift: 0.3             # +-30 % between scenes
    white_balance_drift: 0.1        # +-10 % per colour channel
    vignetting: 0.35
    shot_noise: 0.3
    hand_shadow: 0.35
    jpeg_quality: 0                 # 1-100: MJPEG-like compression; 0 off
