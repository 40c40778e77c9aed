# Two-link robot (Example 3), T = 0.05 s. Read by every node (ros2 run ... --ros-args
# --params-file) and by `python -m blockroots_ros.sim --config`.
/**:
  ros__parameters:
    plant: two_link_robot
    order: 2                      # l: n = l p = 4 states
    seed: 0
    snr_db: 30.0                  # per output, against unit white torques
    uncertainty: 0.04             # |delta H|_inf / |H|_inf
    # Desired closed-loop poles: the open loop's 0.90 +- 0.08j, 0.87, 0.72 made
    # faster and well damped. The solvents are chosen from them ('robust').
    desired_poles_real: [0.85, 0.8, 0.75, 0.7]
    desired_poles_imag: [0.0, 0.0, 0.0, 0.0]
    desired_solvents: [0.0]       # l*m*m numbers, row-major, to give solvents instead; [0.0] = none
    solvent_choice: robust        # robust | gain | balanced | unit
    identifier_method: rml        # rml | rels
    # Sample k observes and controls with the estimate after y(k-1) and updates it
    # with y(k) once u(k) is out: the identifier is off the path from y(k) to u(k).
    # 0 is Fig. 4's order (identify first). Observer and controller must agree.
    estimate_delay: 1
    forgetting: 1.0
    # Change detector: once warm-started, a 20-sample mean of e' Lambda^-1 e (about
    # p = 2 while the model fits; at most 5.30 in 20 runs of 3000 steps at 20 and 30 dB,
    # benchmarks/plant_jumps.py --seeds 10)
    # above this restarts the estimator from its estimate, with P = restart_covariance I
    # and a new warm start on the samples after the change. 0 is off.
    change_threshold: 8.0
    restart_covariance: 1.0
    # After a restart, A and B are re-fitted by least squares on the samples since the
    # change, first after this many (-1: 2.5 l (p + m) = 20), then every half as many
    # (10) until the new warm start; the recursion alone is too slow for a jump to an
    # unstable plant. 0 is off.
    refit_samples: -1
    # After the warm start, the estimate is checked against the batch ML fit of all the
    # samples so far, at 2, 4 and 8 times the warm start's samples, and replaced by it when
    # the likelihood-ratio test rejects it (a warm start in a wrong basin). 0 is off.
    batch_checks: 3
    # The test's level: the chi-square quantile (d = 24 degrees of freedom) the statistic
    # must exceed, 51.2 at 0.999. 0 takes every likelier fit (docs/known_limits.md).
    batch_check_level: 0.999
    # The loop closes without waiting for close_loop_xi on a fitted estimate whose A has a
    # root this many standard deviations outside the unit circle (an unstable plant).
    unstable_evidence: 4.0
    dither: 0.1                   # closed-loop PRBS amplitude, N m
    # Open-loop start-up PRBS amplitude per joint, N m (one number: the same on both).
    # The arm's DC gain has singular values 1.07 and 0.13 rad/N m, the weaker along
    # (-0.31, 0.95), mostly joint 2's torque: 2.5 N m there and 0.5 N m on joint 1 put
    # more of the PRBS into the direction the arm passes least, with the joints swinging
    # about as far (1.36 rad at most over seeds 0-39 against 1.23 with 1 N m on both).
    # xi(1000) < 1 % on 37 of 40 seeds against 33 with 1.0 (benchmarks/robot_seeds.py;
    # docs/known_limits.md, *Excitation per joint*).
    excitation: [0.5, 2.5]
    # Samples each level of that PRBS is held (its clock period): the same amplitude and
    # variance, with the power moved to the low frequencies the arm passes (with 1 N m on
    # both joints: 33 of 40 seeds against 28 with a white PRBS and close_loop_xi 0.01).
    excitation_hold: 6
    u_min: [-20.0, -20.0]
    u_max: [20.0, 20.0]
    # clip | scale | protect_unstable: clip each input, scale the whole u until it fits
    # (keeps its direction), or scale unless that lets an unstable mode of the model grow,
    # then take the input that holds the unstable modes back. After a jump to an unstable
    # or non-minimum-phase robot protect_unstable tracks again on the most seeds
    # (benchmarks/plant_jumps.py --saturation compares them; the README has the counts).
    # Without a jump the robot's u never saturates, so the rule does not matter there.
    saturation: protect_unstable
    design_method: controllable   # controllable | paper (eq. 45 literally; does not place)
    close_loop_xi: 0.005          # close once the estimator's own xi_hat is below this
                                  # (at once if a fitted estimate is surely unstable)
    reference_amplitude: [0.5, 0.25]   # rad, square waves as in Fig. 5
    reference_period: 600              # steps (30 s)
    reference_start: 0
