# Jet (Example 1), sampled by zero-order hold at sample_time.
#
# At 30 dB (the robot's SNR) no identifier can reach xi < 1 % by k = 1000 here: the
# Cramer-Rao bound on E[xi] after 1000 samples is 43 with a PRBS of amplitude 1 and
# still 0.11 at the input limits, amplitude 20 (python benchmarks/jet_identifiability.py).
# The modes at 0.84 and 0.93 are barely reached by the inputs (|w' B| = 0.006 and 0.009 against
# 0.05 and 0.06) and the poles crowd near 1 at T = 0.05 s. This file therefore runs the
# jet with little noise and a stronger open-loop PRBS; `--snr 30` shows the failure.
/**:
  ros__parameters:
    plant: jet
    order: 2
    seed: 0
    snr_db: 80.0
    sample_time: 0.05
    # The desired poles below are z-plane poles for this T: with another sample_time give
    # e^(-T {1.0, 2.1, 3.0, 4.0}) for the same loop (at 0.01 s the numbers below ask for a
    # loop five times faster, and no design on the estimates passes; README, Benchmarks).
    # Open loop {0.975, 0.928, 0.882, 0.839}; desired e^(-T {1.0, 2.1, 3.0, 4.0}), a
    # moderate speed-up. Moving the weakly reached modes further costs gain: with
    # [0.9, 0.85, 0.8, 0.75] the true-model design needs |K_FB| = 3.9e3 (robust
    # solvents) or 99 (smallest gain), and designs on models drawn from the bound at
    # 80 dB place the poles 0.04 and 0.12 off (median); this set: 2.5 and 5e-4.
    desired_poles_real: [0.95, 0.9, 0.86, 0.82]
    desired_poles_imag: [0.0, 0.0, 0.0, 0.0]
    desired_solvents: [0.0]
    # smallest gain: |K_FB| = 2.5 on the true model against 2.0e3 with 'robust'
    solvent_choice: gain
    identifier_method: rml
    forgetting: 1.0
    # The change detector (the default, as in the robot's file; 0 is off). The jet's runs
    # without a jump never trigger it (seeds 0-39, 3000 steps: the same figures with and
    # without it). On a jump to its non-minimum-phase variant at step 1500 the loop
    # tracks again on 10 of seeds 0-9 with it, and on 3 of 10 without it, whose estimates
    # end with xi of 1e2 to 4e4 (docs/known_limits.md, Jet).
    change_threshold: 8.0
    dither: 0.1
    excitation: 5.0
    # Each level of the start-up PRBS held 3 samples (same amplitude and variance, the
    # power moved to the slow modes): the true poles within 1e-3 of the desired ones on 20
    # of seeds 0-19 at step 3000, against 17 with a white PRBS (python -m
    # blockroots_ros.sim --plant jet --seed N, before 2026-12-17; 39 of seeds 0-39
    # now: python benchmarks/robot_seeds.py --plant jet --steps 3000, see the README's
    # "Reproducing the figures"); the outputs swing further open loop.
    excitation_hold: 3
    u_min: [-20.0, -20.0]
    u_max: [20.0, 20.0]
    design_method: controllable
    close_loop_xi: 0.01
    reference_amplitude: [0.5, 0.25]
    reference_period: 600
    reference_start: 0
