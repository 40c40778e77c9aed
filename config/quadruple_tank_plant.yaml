# The quadruple-tank process of K. H. Johansson, "The quadruple-tank process: a
# multivariable laboratory process with an adjustable zero", IEEE Trans. Control Systems
# Technology 8(3), 2000: its linearisation at the minimum-phase operating point P-.
# States: the water levels h1..h4 (cm) about that point; inputs: the two pump voltages
# (V); outputs: the level sensors of the lower tanks, 0.5 V/cm. Cross-sections
# A1 = A3 = 28 cm^2, A2 = A4 = 32 cm^2; time constants T1..T4 = 62, 90, 23, 30 s; pump
# gains k1 = 3.33, k2 = 3.35 cm^3/(V s); valve splits gamma1 = 0.7, gamma2 = 0.6, so
#   A = [[-1/T1, 0, A3/(A1 T3), 0], [0, -1/T2, 0, A4/(A2 T4)], [0, 0, -1/T3, 0],
#        [0, 0, 0, -1/T4]]
#   B = [[g1 k1/A1, 0], [0, g2 k2/A2], [0, (1 - g2) k2/A3], [(1 - g1) k1/A4, 0]]
# Sampled by zero-order hold at dt = 5 s (open-loop poles 0.95, 0.92, 0.85, 0.80).
# quadruple_tank_switch_plant.yaml moves its valves to the non-minimum-phase point.
name: quadruple_tank
type: state_space
continuous: true
dt: 5.0
A: [[-0.016129, 0.0, 0.043478, 0.0],
    [0.0, -0.011111, 0.0, 0.033333],
    [0.0, 0.0, -0.043478, 0.0],
    [0.0, 0.0, 0.0, -0.033333]]
B: [[0.08325, 0.0], [0.0, 0.062812], [0.0, 0.047857], [0.031219, 0.0]]
C: [[0.5, 0.0, 0.0, 0.0], [0.0, 0.5, 0.0, 0.0]]
snr_db: 30
