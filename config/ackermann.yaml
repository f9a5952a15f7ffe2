# ackermann_sim defaults: `ackermann_sim --ros-args --params-file config/ackermann.yaml`.
# A 1:10 RC car. The common parameters are those of config/diff_drive.yaml.
/**:
  ros__parameters:
    wheelbase: 0.26                       # m, rear axle (base_link) to front axle
    track_width: 0.2                      # m
    wheel_radius: 0.05                    # m
    max_steering_angle: 0.5               # rad (bicycle angle); min radius 0.48 m
    max_steering_rate: 2.0                # rad/s; .nan = instant
    cmd_mode: yaw_rate                    # yaw_rate | steering_angle (meaning of angular.z)
    publish_rate: 50.0
    integration: exact
    realtime_priority: 0
    cmd_vel_timeout: 0.5
    use_stamped_vel: false
    enable_odom_tf: true
    odom_frame_id: odom
    base_frame_id: base_link
    tf_frame_prefix: ''
    initial_pose: [0.0, 0.0, 0.0]
    pose_covariance_diagonal: [0.001, 0.001, 0.001, 0.001, 0.001, 0.01]
    twist_covariance_diagonal: [0.001, 0.001, 0.001, 0.001, 0.001, 0.01]
    odom_noise:
      slip_stddev: 0.0
      seed: 0
    publish_path: false
    path_length: 500
    publish_markers: false
    linear:
      x:
        max_velocity: 2.0                 # m/s
        min_velocity: -1.0
        max_acceleration: 2.0             # m/s^2
        max_deceleration: 4.0             # m/s^2
    angular:
      z:
        max_velocity: .nan                # the steering limit bounds the yaw rate
