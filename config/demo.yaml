# The scene of `make demo`: the lecture's two robots in one `world` frame.
# `bringup demo.yaml` starts the `nodes:` below in one process (schema: docs/simulators.md);
# the `demo:` section is read only by the `demo` executable (bringup ignores it).
nodes:
  # robot1: a differential-drive robot with the lecture's wheels (R = 0.05 m, L = 0.15 m).
  # Namespace robot1: topics /robot1/cmd_vel, /robot1/odom, /robot1/joint_states;
  # frames robot1/odom -> robot1/base_link on /tf.
  - type: diff_drive_sim
    name: sim
    namespace: robot1
    parameters:
      wheel_radius: 0.05
      wheel_separation: 0.15
      publish_rate: 50.0
      publish_path: true          # trails and footprints for Foxglove (make demo LIVE=1)
      publish_markers: true
      linear: {x: {max_velocity: 0.5, min_velocity: -0.5, max_acceleration: 1.0}}
      angular: {z: {max_velocity: 2.0, min_velocity: -2.0}}
  # car1: an Ackermann car (bicycle model at the rear axle); cmd_vel's (v, w) becomes a
  # steering angle phi = atan(w L / v).
  - type: ackermann_sim
    name: sim
    namespace: car1
    parameters:
      wheelbase: 0.26
      track_width: 0.2
      max_steering_angle: 0.5
      max_steering_rate: 2.0
      publish_rate: 50.0
      publish_path: true
      publish_markers: true
  # Where each odometry frame sits in the world, and robot1's camera: 5 cm ahead of the body
  # centre, 10 cm up, pitched 0.2 rad down (REP 103 axes: x forward, z up).
  - type: static_transform_publisher
    name: world_frames
    transforms:
      - {parent: world, child: robot1/odom, translation: [0.0, 1.0, 0.0]}
      - {parent: world, child: car1/odom, translation: [-4.0, -1.5, 0.0],
         rotation_rpy: [0.0, 0.0, 0.0]}
      - {parent: robot1/base_link, child: robot1/camera, translation: [0.05, 0.0, 0.1],
         rotation_rpy: [0.0, 0.2, 0.0]}
  # The drivers: a figure eight of two 0.4 m loops at 0.3 m/s (16.8 s), and lane changes
  # of 0.5 m at 0.4 m/s. They start after 2 s so that the recording begins at rest.
  - type: drive_pattern
    name: driver
    namespace: robot1
    parameters: {pattern: figure_eight, speed: 0.3, size: 0.4, repeat: 0, start_delay: 2.0}
  - type: drive_pattern
    name: driver
    namespace: car1
    parameters: {pattern: lane_change, speed: 0.4, size: 0.5, repeat: 0, start_delay: 2.0}

demo:
  duration: 20.0                  # seconds of driving and recording (demo --duration)
  output: runs/demo               # the recording directory (demo --output)
  # The lecture's question: where is the object seen by robot1's camera, in car1's frame?
  question:
    source: robot1/camera         # the object is fixed in this frame ...
    point: [0.5, 0.0, 0.0]        # ... here (m): 0.5 m along the camera's x axis
    target: car1/base_link        # and we want its coordinates in this one
  world: world                    # the common root, for the summary and the plot
  robots: [robot1, car1]          # namespaces: <ns>/odom topics, <ns>/base_link frames
  record:                         # topics for mcap_record (/tf_static is latched)
    - /tf
    - /tf_static
    - /robot1/odom
    - /robot1/joint_states
    - /robot1/cmd_vel
    - /robot1/markers
    - /car1/odom
    - /car1/joint_states
    - /car1/cmd_vel
    - /car1/markers
