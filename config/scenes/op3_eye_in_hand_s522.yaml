# Scene "op3_eye_in_hand_s522" (the §5.2.2 analogue for the Robotis OP3): the scene
# "eye_in_hand_s522" (reference image 1.55 m ahead and rotated 10 deg, goal (1.55, 0, 0.17453),
# a tube 0.9 m ahead, 0.12 m to the left) with the poster 5 cm above the OP3's head camera and the
# tube scaled by the camera heights (0.40 m for 0.44 m). The robot is the experiment's.
mujoco_sim:
  ros__parameters:
    scene_name: op3_eye_in_hand_s522 # scene identifier (-)
    floor_texture: false       # checkered floor texture (costs ~3 ms per 640x480 frame) (-)
    robot:
      x: 0.0                   # initial base x in the world (m)
      y: 0.0                   # initial base y in the world (m)
      yaw: 0.0                 # initial trunk yaw (rad)
    poster:
      enabled: true            # whether the poster exists (-)
      x: 3.12570               # poster face centre x = 1.55 + 1.6 cos(10 deg) (m)
      y: 0.27784               # poster face centre y = 1.6 sin(10 deg) (m)
      z: 0.51                  # poster face centre height (m): 5 cm above the OP3 head camera, as NAO's
      yaw: 3.31612558          # world yaw of the face normal = pi + 10 deg: it faces the goal (rad)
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
        x: 0.9                 # centre x on the floor, 0.9 m ahead of the initial pose (m)
        y: 0.12                # centre y on the floor (m)
        yaw: 0.0               # yaw (rad)
        size: [0.05, 0.40]     # radius, height (m): the paper's 0.44 m tube scaled by the camera heights (0.461 / 0.502)
