# diff_drive_sim defaults: `diff_drive_sim --ros-args --params-file config/diff_drive.yaml`.
# `/**` matches any node name and namespace. Doubles must be written with a decimal point.
# Limits: NaN (`.nan`) means no limit; ros2_controllers' parameter names.
/**:
  ros__parameters:
    # The lecture's robot: R = 0.05 m, L = 0.15 m.
    wheel_radius: 0.05
    wheel_separation: 0.15
    wheel_separation_multiplier: 1.0      # > 1: skid steer (effective track)
    publish_rate: 50.0                    # Hz (wall clock)
    integration: exact                    # exact | rk2 | euler
    realtime_priority: 0                  # 1..99: SCHED_FIFO stepping (root or ulimit -r)
    cmd_vel_timeout: 0.5                  # s; 0 disables
    use_stamped_vel: false                # true: cmd_vel is geometry_msgs/TwistStamped
    enable_odom_tf: true                  # odom -> base_link on /tf
    odom_frame_id: odom
    base_frame_id: base_link
    tf_frame_prefix_enable: true
    tf_frame_prefix: ''                   # '' = the node namespace ('/robot1' -> 'robot1/')
    initial_pose: [0.0, 0.0, 0.0]         # x (m), y (m), yaw (rad) in the odom frame
    pose_covariance_diagonal: [0.001, 0.001, 0.001, 0.001, 0.001, 0.01]
    twist_covariance_diagonal: [0.001, 0.001, 0.001, 0.001, 0.001, 0.01]
    odom_noise:
      slip_stddev: 0.0                    # relative wheel slip; > 0 publishes ground_truth
      seed: 0
    publish_clock: false                  # true: publish /clock, run at speed_factor
    speed_factor: 1.0
    publish_path: false                   # nav_msgs/Path trail on `path`
    path_length: 500
    publish_markers: false                # visualization_msgs/MarkerArray on `markers`
    linear:
      x:
        max_velocity: 1.0                 # m/s
        min_velocity: -1.0                # m/s
        max_acceleration: .nan            # m/s^2
        max_deceleration: .nan            # m/s^2 (sign ignored)
        max_jerk: .nan                    # m/s^3
    angular:
      z:
        max_velocity: 3.0                 # rad/s
        min_velocity: -3.0
        max_acceleration: .nan
        max_deceleration: .nan
        max_jerk: .nan
