# Scene "eye_to_hand" (paper Sec. 5.2.1): a fixed camera above the walking area observes the dot
# pattern mounted on the robot; a box obstacle stands between the robot and its goal.
mujoco_sim:
  ros__parameters:
    scene_name: eye_to_hand    # scene identifier (-)
    floor_texture: false       # checkered floor texture (costs ~3 ms per 640x480 frame) (-)
    robot:
      x: 0.0                   # initial base x in the world (m)
      y: 0.0                   # initial base y in the world (m)
      yaw: 0.0                 # initial trunk yaw (rad)
    pattern:
      enabled: true            # whether the dot pattern plate is mounted on the robot (-)
      rows: 3                  # dot rows (-)
      cols: 4                  # dot columns (-)
      pitch_px: 60             # dot pitch in the texture (px)
      radius_px: 14            # dot radius in the texture (px)
      margin_px: 40            # texture margin (px)
      metres_per_px: 0.0008    # physical size of one texture pixel (m)
    fixed_camera:
      x: 0.8                   # fixed top camera position x (m)
      y: 0.0                   # fixed top camera position y (m)
      z: 2.4                   # fixed top camera height (m), looking straight down
      yaw: 0.0                 # world direction of the image top (rad)
      fovy: 60.0               # vertical field of view (deg)
      width: 640               # image width (px)
      height: 480              # image height (px)
    obstacle_names: [block]    # names of the obstacles described under "obstacles" (-)
    obstacles:
      block:
        shape: box             # 'cylinder' (size: radius, height) or 'box' (size: lx, ly, lz)
        x: 0.8                 # centre x on the floor (m)
        y: 0.1                 # centre y on the floor (m)
        yaw: 0.0               # yaw (rad)
        size: [0.1, 0.1, 0.2]  # lx, ly, lz (m)
