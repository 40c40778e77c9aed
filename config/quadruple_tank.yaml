# The self-tuning loop on Johansson's quadruple-tank process (config/quadruple_tank_plant.yaml),
# a plant given as a file. The settings are the robot's, scaled to the tank's units;
# none was tuned on it. `plant: quadruple_tank_switch_plant.yaml` (or `--set
# plant=quadruple_tank_switch_plant.yaml` in benchmarks/robot_seeds.py) turns its valves
# to the non-minimum-phase point at sample 1500.
/**:
  ros__parameters:
    plant: quadruple_tank_plant.yaml  # a plant file; found in this folder
    order: 2                      # l: n = l p = 4 states
    seed: 0
    snr_db: 30.0                  # per output, against unit white pump voltages
    sample_time: 5.0              # s; the plant file's dt
    desired_poles_real: [0.9, 0.85, 0.8, 0.75]   # time constants 47-17 s
    desired_poles_imag: [0.0, 0.0, 0.0, 0.0]
    desired_solvents: [0.0]
    solvent_choice: robust
    identifier_method: rml
    estimate_delay: 1
    forgetting: 1.0
    change_threshold: 8.0
    restart_covariance: 1.0
    refit_samples: -1
    batch_checks: 3
    batch_check_level: 0.999
    unstable_evidence: 4.0
    dither: 0.05                  # closed-loop PRBS amplitude, V
    excitation: 0.5               # open-loop start-up PRBS amplitude, V
    excitation_hold: 6
    u_min: [-3.0, -3.0]           # V about the operating point
    u_max: [3.0, 3.0]
    saturation: protect_unstable
    design_method: controllable
    close_loop_xi: 0.005
    reference_amplitude: [1.0, 0.5]    # V of level sensor: 2 cm and 1 cm
    reference_period: 600              # samples (50 min)
    reference_start: 0
