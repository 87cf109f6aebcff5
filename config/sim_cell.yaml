# Parameters of the simulated cell: ros2 run pointing_teach sim_cell --ros-args --params-file sim_cell.yaml
sim_cell:
  ros__parameters:
    fps: 10.0
    frame_id: camera_optical
    seed: 0
    split: test                     # emoji held out from training; 'train' for seen ones
    noise_sigma: 2.0
    emulator_link: ''               # empty: $ROS_HOME/pointing_teach/sim_magician
    emulator_time_scale: 1.0        # 1.0 real time, 0.1 ten times faster
