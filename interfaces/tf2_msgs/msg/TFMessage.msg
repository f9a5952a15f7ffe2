# All the transforms one sender publishes at once, on /tf or /tf_static.
geometry_msgs/TransformStamped[] transforms
