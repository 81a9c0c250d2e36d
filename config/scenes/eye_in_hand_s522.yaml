# Scene "eye_in_hand_s522" (paper Sec. 5.2.2): the reference image is taken 1.55 m ahead of the
# initial pose and rotated 10 deg from it, and a 0.44 m tube stands 0.9 m ahead of the initial
# pose. Robot start (0, 0, 0); goal base pose (1.55, 0, 0.17453) (1.55 m ahead, 10 deg to the
# left). The poster faces the goal: its centre is 1.6 m ahead of the goal base along the goal
# heading (the head camera, 0.088 m ahead of the goal point, then sees it from 1.512 m, as in the
# s51 runs). The tube is offset 0.12 m to the left of the straight path so that the avoidance
# has a side to choose (decision: the paper does not give the lateral offset).
mujoco_sim:
  ros__parameters:
    scene_name: eye_in_hand_s522  # scene identifier (-)
    floor_texture: false       # checkered floor texture (costs ~3 ms per 640x480 frame) (-)
    robot:
      x: 0.0                   # initial base x in the world (m)
      y: 0.0                   # initial base y in the world (m)
      yaw: 0.0                 # initial trunk yaw (rad)
    poster:
      enabled: true            # whether the poster exists (-)
      x: 3.12570               # poster face centre x = 1.55 + 1.6 cos(10 deg) (m)
      y: 0.27784               # poster face centre y = 1.6 sin(10 deg) (m)
      z: 0.55                  # poster face centre height (m)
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
        size: [0.05, 0.44]     # radius, height (m): the paper's 0.44 m tube standing up
