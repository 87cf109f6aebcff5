# Parameters of the operator's web console: ros2 run pointing_teach console --ros-args --params-file console.yaml
console:
  ros__parameters:
    host: 127.0.0.1          # another address needs the token (generated and printed if empty)
    port: 8080
    token: ''                # empty: none on localhost
    jpeg_quality: 80
    state_period_s: 0.5      # how often open pages get the arm, calibration and library state
    library_period_s: 5.0    # how often the localizer's library is listed while a page is open
    service_timeout_s: 15.0  # teach, find, calibrate, library/list, rename, forget
    motion_timeout_s: 60.0   # pick, home
    stop_timeout_s: 2.0      # dobot/stop, dobot/clear_alarms
