# Scene "poster" (paper Sec. 5.1): the eye_in_hand scene without the tube -- the textured poster
# on a wall ahead of the robot only; the head camera servoes on the poster (no obstacle).
mujoco_sim:
  ros__parameters:
    scene_name: poster         # scene identifier (-)
    floor_texture: false       # checkered floor texture (costs ~3 ms per 640x480 frame) (-)
    robot:
      x: 0.0                   # initial base x in the world (m)
      y: 0.0                   # initial base y in the world (m)
      yaw: 0.0                 # initial trunk yaw (rad)
    poster:
      enabled: true            # whether the poster exists (-)
      x: 2.6                   # poster face centre x (m)
      y: 0.0                   # poster face centre y (m)
      z: 0.55                  # poster face centre height (m)
      yaw: 3.141592653589793   # world yaw of the face normal (rad); pi faces the -x direction
      width: 1.2               # poster width (m)
      height: 0.9              # poster height (m)
      seed: 7                  # texture seed of humanoid_vs_ros.sim.texture.poster (-)
      wall: true               # put a grey wall behind the poster (-)
    fixed_camera:
      x: 1.0                   # fixed top camera position x (m)
      y: 0.0                   # fixed top camera position y (m)
      z: 3.0                   # fixed top camera height (m), looking straight down
      yaw: 0.0                 # world direction of the image top (rad)
      fovy: 60.0               # vertical field of view (deg)
      width: 640               # image width (px)
      height: 480              # image height (px)
    # no obstacles (the §5.1 runs): obstacle_names omitted
