# Jet (Example 1), sampled by zero-order hold at sample_time.
/**:
  ros__parameters:
    plant: jet
    order: 2
    seed: 0
    snr_db: 30.0
    sample_time: 0.05
    # Open loop e^(-T {0.5, 1.5, 2.5, 3.5}) = {0.975, 0.928, 0.882, 0.839}; desired
    # e^(-T {2.1, 3.3, 4.5, 5.8}) = {0.9, 0.85, 0.8, 0.75}: about twice as fast.
    desired_poles_real: [0.9, 0.85, 0.8, 0.75]
    desired_poles_imag: [0.0, 0.0, 0.0, 0.0]
    desired_solvents: [0.0]
    solvent_choice: robust
    identifier_method: rml
    forgetting: 1.0
    dither: 0.1
    excitation: 1.0
    u_min: [-20.0, -20.0]
    u_max: [20.0, 20.0]
    design_method: controllable
    close_loop_xi: 0.01
    reference_amplitude: [0.5, 0.25]
    reference_period: 600
    reference_start: 0
