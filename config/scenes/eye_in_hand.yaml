# Scene "eye_in_hand" (paper Sec. 5.2.2): a textured poster on a wall ahead of the robot and the
# 0.44 m tube standing 0.9 m ahead of the initial pose; the head camera servoes on the poster.
mujoco_sim:
  ros__parameters:
    scene_name: eye_in_hand    # scene identifier (-)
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
    obstacle_names: [tube]     # names of the obstacles described under "obstacles" (-)
    obstacles:
      tube:
        shape: cylinder        # 'cylinder' (size: radius, height) or 'box' (size: lx, ly, lz)
        x: 0.9                 # centre x on the floor (m)
        y: 0.12                # centre y on the floor (m)
        yaw: 0.0               # yaw (rad)
        size: [0.05, 0.44]     # radius, height (m): the paper's 0.44 m tube standing up
