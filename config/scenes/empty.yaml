# Scene "empty": flat floor, no target, no obstacle (standing and walking tests).
mujoco_sim:
  ros__parameters:
    scene_name: empty          # scene identifier (-)
    floor_texture: false       # checkered floor texture (costs ~3 ms per 640x480 frame) (-)
    robot:
      x: 0.0                   # initial base x in the world (m)
      y: 0.0                   # initial base y in the world (m)
      yaw: 0.0                 # initial trunk yaw (rad)
    fixed_camera:
      x: 1.0                   # fixed top camera position x (m)
      y: 0.0                   # fixed top camera position y (m)
      z: 3.0                   # fixed top camera height (m), looking straight down
      yaw: 0.0                 # world direction of the image top (rad)
      fovy: 60.0               # vertical field of view (deg)
      width: 640               # image width (px)
      height: 480              # image height (px)
    # no obstacles: obstacle_names omitted (an empty list has no type in a ROS 2 parameter file)
