# quadruple_tank_plant.yaml (Johansson 2000, the minimum-phase point P-) whose valves are
# turned at sample 1500 (125 min) to the non-minimum-phase point P+ of the same paper:
# gamma1 = 0.43, gamma2 = 0.34, k1 = 3.14, k2 = 3.29 cm^3/(V s), T1..T4 = 63, 91, 39,
# 56 s. Most of each pump's flow then goes to the upper tank on the other side, and the
# plant gains a transmission zero at s = +0.0128 rad/s (P-: -0.0174 and -0.0594). The
# matrices are continuous-time, like the plant's, and sampled with it.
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
schedule:
  - step: 1500
    label: nonminimum_phase
    A: [[-0.015873, 0.0, 0.025641, 0.0],
        [0.0, -0.010989, 0.0, 0.017857],
        [0.0, 0.0, -0.025641, 0.0],
        [0.0, 0.0, 0.0, -0.017857]]
    B: [[0.048221, 0.0], [0.0, 0.034956], [0.0, 0.07755], [0.055931, 0.0]]
