# Parameters of the camera node: ros2 run pointing_teach camera --ros-args --params-file camera.yaml
camera:
  ros__parameters:
    source: '0'              # device index, /dev/videoN, video file, image folder, image, synthetic
    width: 640               # 0 keeps the source size
    height: 480
    fps: 30.0
    frame_id: camera_optical
    loop: true
    encoding: bgr8
    reliability: reliable    # best_effort for lossy links
    publish_compressed: false   # true: also image_raw/compressed (JPEG) for viewers
    open_retry_s: 5.0
    camera_name: camera
    # The YAML camera_calibration writes (camera_info_manager's format), published on camera_info
    # with each frame at exactly its image size; empty publishes no camera_info.
    camera_info_url: ''      # e.g. file://${ROS_HOME}/camera_info/${NAME}.yaml
