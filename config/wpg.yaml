# Walking pattern generator (Herdt-style linear MPC, paper §2.1, eqs. (1)-(2)).
# The robot's own parameters (com_height, single_support, double_support, start_duration, the
# step limits step_*, foot_spacing and the foot outline foot_*) come from its profile
# (config/robots/<robot>.yaml, `walking` and `feet.outline_left`); a value given here overrides it.
# Durations must be whole multiples of sampling_period, itself a multiple of control_period.
walking_generator:
  ros__parameters:
    control_period: 0.01           # output (WalkingSample) period, s (100 Hz)
    sampling_period: 0.1           # MPC sampling period T and re-plan period, s
    horizon: 16                    # MPC horizon N, number of samples (N * T = 1.6 s preview)
    n_footsteps: 2                 # previewed footsteps m that are QP decision variables, count
    gravity: 9.81                  # gravity g, m/s^2
    freeze_time: 0.2               # swing target no longer re-optimised this long before landing, s
    velocity_window: 1.4           # CoM velocity tracked as its mean over this window (gait cycle), s
    alpha: 1.0e-5                  # cost weight on the CoM jerk, (s^3/m)^2 (eq. (2) alpha)
    beta: 1.0                      # cost weight on CoM velocity tracking, (s/m)^2 (eq. (2) beta)
    gamma: 1.0                     # cost weight on ZMP to support-foot centre, 1/m^2 (eq. (2) gamma)
    footstep_regularization: 1.0e-2  # weight pulling footsteps to their nominal place, 1/m^2
    zmp_margin: 0.01               # security margin of the ZMP inside the foot outline, m
    swing_height: 0.02             # swing-foot lift height at mid-swing, m
    capability_factor: 0.9         # references saturated to this fraction of the step limits, 1
    zero_velocity_threshold: 1.0e-4  # |reference| below this (m/s, rad/s) means stop, m/s
    qp_eps_abs: 1.0e-10            # ProxSuite absolute tolerance on the residuals, 1 (QP units)
    qp_max_iter: 1000              # ProxSuite iteration limit, count
    qp_polish: false               # refine the answer on its active set (exact KKT solve), bool
    qp_duality_gap: 1.0e-10        # ProxSuite tolerance on the duality gap (optimality), 1 (QP units)
    qp_mu_in: 1.0e-6               # ProxSuite initial proximal step of the duals, 1 (QP units)
    qp_rho: 1.0e-9                 # ProxSuite primal proximal parameter, 1 (QP units)
    qp_preconditioner: false       # Ruiz equilibration of each QP before solving, bool
    solver_failure_limit: 5        # failed re-plans in a row after which the robot stays stopped, count
