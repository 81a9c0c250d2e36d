# humanoid_vs_ros.nodes.clock: Clock master without a simulator (hvs-clock): ``/clock`` ticks in lockstep or real time.
# Generated from the node's parameter specs by `python -m humanoid_vs_ros.tools.node_params`: edit the specs, not this file.
clock:
  ros__parameters:
    use_sim_time: false      # a clock master keeps wall time [-]
    lockstep_mode: lockstep  # clock mode: lockstep (wait for every due participant's ack) | realtime (wall-paced) [-], one of ['lockstep', 'realtime']
    tick_period: 0.01        # simulation time between ticks [s], (0, 1]
    participants: []         # node names whose ack is awaited at their instants (set by hvs-experiment) [-]
    wait_for: []             # extra nodes that must subscribe to /clock before the first tick [-]
    ack_timeout: 1.0         # lockstep: wall time between two log lines (and /clock re-sends) while an instant waits for its acks; never skipped [s], (0, 60]
    start_timeout: 60.0      # wall time between two log lines while the first tick waits for the participants [s], (0, 600]
    t_end: 0.0               # last tick time; 0 = run until stopped [s], [0, 1e+06]
