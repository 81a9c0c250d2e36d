# Closed loop of Fig. 2, eye-in-hand PBVS with the TBG law (22)-(24) toward the poster, with the
# nodes' default parameters (scene eye_in_hand, config/<node>.yaml): the smallest complete graph.
# See open_loop_walk.yaml for the format.
experiment:
  description: eye-in-hand PBVS + TBG (22)-(24) toward the poster, default parameters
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
