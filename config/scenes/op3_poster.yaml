# Scene "op3_poster" (the §5.1 analogue for the Robotis OP3): the scene "poster" with the poster
# lowered to the OP3's head camera height; the robot is chosen by the experiment (geometry.robot).
mujoco_sim:
  ros__parameters:
    scene_name: op3_poster        # scene identifier (-)
    floor_texture: false       # checkered floor texture (costs ~3 ms per 640x480 frame) (-)
    robot:
      x: 0.0                   # initial base x in the world (m)
      y: 0.0                   # initial base y in the world (m)
      yaw: 0.0                 # initial trunk yaw (rad)
    poster:
      enabled: true            # whether the poster exists (-)
      x: 2.6                   # poster face centre x (m)
      y: 0.0                   # poster face centre y (m)
      z: 0.51                  # poster face centre height (m): 5 cm above the OP3 head camera (0.461 m), as NAO's poster is above its 0.502 m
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
