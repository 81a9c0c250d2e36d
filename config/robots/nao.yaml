# Robot profile: NAO V5, the numbers every layer of the package reads for this robot
# (loaded by name: humanoid_vs_ros.robot.profiles.load_profile('nao')).
# Source: the nao_description URDF/xacro of the ros-naoqi nao_robot repository (BSD licence,
# University of Freiburg), as summarised in shared/reference/nao.md. Metres, radians unless a
# key says _deg, kilograms, newton-metres. Left-side values; the right side mirrors y.
name: nao
mjcf: generated                  # robot/model.py builds the MJCF from primitives and these numbers
ik: nao_analytic                 # closed-form leg IK with the coupled HipYawPitch (robot/ik.py)
root_body: torso                 # free-floating body; its frame is NAO's torso link frame
root_joint: root                 # the free joint of root_body

joints:
  left_leg: [LHipYawPitch, LHipRoll, LHipPitch, LKneePitch, LAnklePitch, LAnkleRoll]
  right_leg: [RHipYawPitch, RHipRoll, RHipPitch, RKneePitch, RAnklePitch, RAnkleRoll]
  head: [HeadYaw, HeadPitch]      # yaw, then pitch (positive pitch looks down)
  coupled: {RHipYawPitch: LHipYawPitch}   # follower: leader (one motor on NAO)
  # actuator names equal the joint names; every joint but the coupled followers has one
  # lower, upper (rad), effort (N m), velocity (rad/s); right roll joints mirror the left
  limits:
    LHipYawPitch: [-1.14529, 0.740718, 3.348, 4.16]
    LHipRoll: [-0.379435, 0.79046, 3.348, 4.16]
    LHipPitch: [-1.53589, 0.48398, 3.023, 6.40]
    LKneePitch: [-0.0923, 2.11255, 3.023, 6.40]
    LAnklePitch: [-1.18944, 0.922581, 3.023, 6.40]
    LAnkleRoll: [-0.397761, 0.768992, 3.348, 4.16]
    RHipYawPitch: [-1.14529, 0.740718, 3.348, 4.16]
    RHipRoll: [-0.79046, 0.379435, 3.348, 4.16]
    RHipPitch: [-1.53589, 0.48398, 3.023, 6.40]
    RKneePitch: [-0.0923, 2.11255, 3.023, 6.40]
    RAnklePitch: [-1.18944, 0.922581, 3.023, 6.40]
    RAnkleRoll: [-0.768992, 0.397761, 3.348, 4.16]
    HeadYaw: [-2.08567, 2.08567, 1.547, 8.27]
    HeadPitch: [-0.671952, 0.514872, 1.532, 7.19]

# Leg kinematics of the IK and the generated model (torso link frame).
legs:
  hip_offset_y: 0.050
  hip_offset_z: -0.085
  hip_yaw_pitch_axis_left: [0.0, 0.7071, -0.7071]
  thigh_length: 0.100
  tibia_length: 0.1029
  foot_height: 0.04511           # ankle joint above the sole

body:
  neck_offset_z: 0.1265          # HeadYaw joint above the torso origin
  shoulder_offset: [0.0, 0.098, 0.100]
  # link masses (kg), per side where paired; total 5.305 kg
  masses:
    torso: 1.04956
    neck: 0.07842
    head: 0.60533
    pelvis: 0.06981
    hip: 0.14053
    thigh: 0.38968
    tibia: 0.30142
    ankle: 0.13416
    foot: 0.17184
    shoulder: 0.09304
    bicep: 0.15777
    elbow: 0.06483
    forearm: 0.07761
    hand: 0.18533
  paired: [pelvis, hip, thigh, tibia, ankle, foot, shoulder, bicep, elbow, forearm, hand]

# Cameras, poses in the head frame; pitch down about the head's y axis.
cameras:
  head:
    name: CameraTop
    in_head: [0.05871, 0.0, 0.06364]
    pitch: 0.0209
    width: 640
    height: 480
    hfov_deg: 60.9
    vfov_deg: 47.6
  bottom:
    name: CameraBottom
    in_head: [0.05071, 0.0, 0.01774]
    pitch: 0.6929
    width: 640
    height: 480
    hfov_deg: 60.9
    vfov_deg: 47.6
  depth:                         # the paper's RGB-D (Asus Xtion Pro Live) on top of the head
    name: CameraDepth
    in_head: [0.02, 0.0, 0.128]
    width: 320
    height: 240
    hfov_deg: 58.0
    vfov_deg: 45.0
    range: [0.5, 3.5]            # usable depth, m

# Feet: sole frame origin at the ankle's vertical projection onto the sole, x toward the toes.
feet:
  outline_left: [-0.047, 0.110, -0.038, 0.050]   # x_min, x_max, y_min, y_max (157 x 88 mm)
  geoms: {left: l_sole, right: r_sole}
  bodies: {left: l_ankle, right: r_ankle}
  sole_sites: {left: l_sole, right: r_sole}
  # FSR positions (x, y) in the left sole frame; the right foot mirrors y
  fsr_left:
    front_left: [0.07025, 0.0299]
    front_right: [0.07025, -0.0231]
    rear_left: [-0.03025, 0.0299]
    rear_right: [-0.02965, -0.0191]

# Eye-to-hand dot pattern: plate centre in the root body's frame (on a pole above the head).
pattern_mount: [-0.05, 0.0, 0.30]

# Walking generator defaults that belong to the robot (config/wpg.yaml holds the rest; a value
# there overrides one here). The arbiter's walking limits are computed from these step limits.
walking:
  com_height: 0.26               # constant CoM height h of the cart-table model (knees bent), m
  single_support: 0.5            # single-support (swing) duration, s
  double_support: 0.2            # double-support duration after each landing, s
  start_duration: 0.3            # weight transfer from standing to the first stance foot, s
  step_forward_min: -0.04        # smallest forward step, previous-foot frame, m
  step_forward_max: 0.08         # largest forward step, previous-foot frame, m
  step_lateral_min: 0.088        # smallest lateral foot spacing, previous-foot frame, m
  step_lateral_max: 0.16         # largest lateral foot spacing, previous-foot frame, m
  step_turn_max: 0.5             # largest yaw change between consecutive footsteps, rad
  foot_spacing: 0.1              # lateral spacing of the feet when standing / stopping, m
