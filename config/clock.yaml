# Clock master without a simulator (humanoid_vs_ros.nodes.clock, hvs-clock): publishes /clock ticks,
# in lockstep with the participants or paced by the wall clock. The MuJoCo sim bridge replaces it.
clock:
  ros__parameters:
    use_sim_time: false          # the clock master keeps wall time itself [-]
    lockstep_mode: lockstep      # lockstep (wait for every participant's ack) | realtime (wall-paced) [-]
    tick_period: 0.01            # simulation time between ticks [s], (0, 1]
    participants: []             # node names whose ack is awaited each tick (set by hvs-experiment) [-]
    wait_for: []                 # extra nodes that must subscribe to /clock before the first tick [-]
    ack_timeout: 1.0             # wall time after which a missing ack is logged and skipped [s], (0, 60]
    start_timeout: 60.0          # longest wall wait for the participants before starting anyway [s], (0, 600]
    t_end: 0.0                   # last tick time; 0 = run until stopped [s], [0, 1e6]
