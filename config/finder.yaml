# Parameters of the finder: ros2 run pointing_teach finder --ros-args --params-file finder.yaml
finder:
  ros__parameters:
    weights: ''              # must be the weights the objects were taught with
    precision: auto          # backbone arithmetic: auto (bfloat16 where native), float32, bfloat16
    device: auto             # where the model runs: auto (a CUDA GPU if any), cpu, cuda, cuda:N
    library_dir: ''          # empty: $ROS_HOME/pointing_teach/objects, shared with the localizer
    object: ''               # id to find; empty: the most recently taught object
    track: false             # true: find the object in every new frame, publish object_pixel
    max_image_age_s: 2.0
    # confidence_threshold defaults to the threshold shipped with the weights; set it to override.
