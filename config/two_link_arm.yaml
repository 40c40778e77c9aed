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
