# Closed loop of Fig. 2, eye-in-hand PBVS with the TBG law. Needs the sim bridge, walking
# generator and tracker nodes (being written from the simulation, walking and vision modules);
# until they exist, hvs-experiment reports "module ... is not available in this build".
# See open_loop_walk.yaml for the format.
experiment:
  description: eye-in-hand PBVS + TBG (22)-(24) toward the poster (needs sim, wpg, tracker)
  mode: lockstep
  tick_period: 0.01
  duration: 45.0
  convergence_hold: 2.0
nodes:
  sim_bridge:
    entry: sim_bridge
  walking_generator:
    params: {}
  tracker:
    params: {}
  servo_controller:
    params:
      configuration: eye_in_hand
      scheme: pbvs
      upstream: [tracker]
  arbiter:
    params:
      law: tbg
      obstacle_mode: none
      upstream: [servo_controller]
