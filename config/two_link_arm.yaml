# Nonlinear two-link arm (rigid-body dynamics, gravity, friction; see core/arm.py),
# held at theta1 = 45 deg, theta2 = 30 deg, T = 0.05 s.
/**:
  ros__parameters:
    plant: two_link_arm
    order: 2
    seed: 0
    snr_db: 30.0
    # linearisation: |z| = 0.993 (pair), 0.761 (pair); desired about twice as fast
    desired_poles_real: [0.97, 0.95, 0.75, 0.7]
    desired_poles_imag: [0.0, 0.0, 0.0, 0.0]
    desired_solvents: [0.0]
    solvent_choice: robust
    identifier_method: rml
    forgetting: 1.0
    # The change detector is off here (the default is 8): the arm does not change, but its
    # nonlinearity trips the detector, and a restart with ANFIS on can run away. Seeds
    # 0-9, 3000 steps, ANFIS on: with 8, seed 9 restarted twice and swung away (tracking
    # RMS 2.7e3 rad); with 0 all ten track (0.048-0.061 rad). ANFIS off: with 8 seeds 3
    # and 9 restart, and seed 3 tracks at 0.63 rad instead of running away (1.6e3 rad).
    change_threshold: 0.0
    anfis: true                  # online ANFIS correction: on, see README (ANFIS on the arm)
    dither: 0.05
    excitation: 0.5              # N m; link 2 has about 1.2 N m of torque margin
    u_min: [-3.0, -1.0]
    u_max: [3.0, 1.0]
    design_method: controllable
    close_loop_xi: 0.01
    reference_amplitude: [0.1, 0.05]
    reference_period: 600
    reference_start: 0
