# Example 2's ARMAX process, as a plant to control (sample time 1).
/**:
  ros__parameters:
    plant: armax_example
    order: 2
    sample_time: 1.0              # Example 2's T; every node stamps sample k at k T
    seed: 0
    snr_db: 20.0
    desired_poles_real: [0.6, 0.5, 0.4, 0.3]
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
    reference_amplitude: [1.0, 0.5]
    reference_period: 100
    reference_start: 0
