# Parameters of the localizer: ros2 run pointing_teach localizer --ros-args --params-file localizer.yaml
localizer:
  ros__parameters:
    weights: ''              # empty: the weights shipped with the package
    precision: auto          # backbone arithmetic: auto (bfloat16 where native), float32, bfloat16
    device: auto             # where the model runs: auto (a CUDA GPU if any), cpu, cuda, cuda:N
    turns: 0                 # objects taught at 1 or 12 turns (lying any way round); 0: the file's first, 1;
                             # the localizer and the finder need the same
    threads: 0               # torch CPU threads, 0: one a core
    library_dir: ''          # empty: $ROS_HOME/pointing_teach/objects (ROS_HOME: ~/.ros)
    label: ''                # id of the next taught object; empty: object-1, object-2, ...
    exemplar_crop_px: 48     # side of the exemplar crop stored with each object
    max_image_age_s: 2.0     # teach refuses a latest image older than this
    still_frames: 3          # teach sees the mean of the newest 3 frames where they agree (less noise); 1: the newest
    table_view: true         # with a calibration: the model sees a top-down view of the table
    calibration_file: ''     # empty: the calibration node's, $ROS_HOME/pointing_teach/calibration.yaml
    object_size_mm: 16.25    # typical object size: the view shows it at the model's trained 26 px
    view_box_mm: [0.0, 0.0, 0.0, 0.0]  # robot x_min, x_max, y_min, y_max the view keeps to; empty: all it sees
    max_view_px: 1024        # longest side of the table view
    require_hand: true       # refuse to teach when the weights' hand test sees no pointing hand
    # hand_threshold defaults to the one shipped with the weights; set it to override.
    # max_attention_elsewhere and hand_reach_px, the tests of a teach on another object, default
    # to the weights file's (the shipped: 0.45 and [30.0, 100.0]; a file without them: off).
    library_object: ''       # the object library/forget and library/rename act on
    library_new_id: ''       # the id library/rename gives it
    auto_teach: false        # hands-free: teach when the hand holds still over an object
    auto_teach_hold_s: 2.0
    auto_teach_radius_px: 12.0     # how far the pointed-at spot may wander while still
    auto_teach_min_confidence: 0.3 # below it no hand counts as pointing (the hand left)
    auto_teach_period_s: 0.5       # how often the hand is looked for while auto_teach is on
