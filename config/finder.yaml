# Parameters of the finder: ros2 run pointing_teach finder --ros-args --params-file finder.yaml
finder:
  ros__parameters:
    weights: ''              # must be the weights the objects were taught with
    precision: auto          # backbone arithmetic: auto (bfloat16 where native), float32, bfloat16
    device: auto             # where the model runs: auto (a CUDA GPU if any), cpu, cuda, cuda:N
    turns: 0                 # objects taught at 1 or 12 turns (lying any way round); 0: the file's first, 1;
                             # the localizer and the finder need the same
    threads: 0               # torch CPU threads, 0: one a core; 1 on a 2-core machine tracks every frame
    library_dir: ''          # empty: $ROS_HOME/pointing_teach/objects, shared with the localizer
    object: ''               # id to find; empty: the most recently taught object
    match_light: true        # scale frames to the light the object was taught in (exposure drift)
    centre_on_object: true   # answer the middle of the object's pixels, not the model's peak on it
    track: false             # true: find the object in every new frame, publish object_pixel
    track_window_px: 158     # tracking searches this window around where the object was
    track_window_views: 1    # with this many of the model's mirrored views (fewer: faster)
    track_full_search_s: 2.0 # and the whole view this often (and when the window loses it)
    max_image_age_s: 2.0
    still_frames: 3          # find (not track) sees the mean of the newest 3 frames where they agree (less noise); 1: the newest
    table_view: true         # with a calibration: the model sees a top-down view of the table
    calibration_file: ''     # empty: the calibration node's, $ROS_HOME/pointing_teach/calibration.yaml
    object_size_mm: 16.25    # typical object size: the view shows it at the model's trained 26 px
    view_box_mm: [0.0, 0.0, 0.0, 0.0]  # robot x_min, x_max, y_min, y_max the view keeps to; empty: all it sees
    max_view_px: 1024        # longest side of the table view
    # confidence_threshold defaults to the threshold shipped with the weights; set it to override.
