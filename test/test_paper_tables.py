import io

import numpy as np

from blockroots_ros.paper_tables import example1_rows, example3_rows, print_table


def test_example1_rows_hold_the_paper_within_tolerance():
    rows = {name: difference for name, _, _, difference, _ in example1_rows()}
    assert rows['A_o'] < 5e-5
    assert rows['B_o'] < 5e-5
    assert rows['L_o = T_o^-1 L from printed S_i'] < 0.01
    assert rows['S_1 from printed V (rel. Frobenius)'] < 0.03
    assert rows['S_2 from printed V (rel. Frobenius)'] < 0.03


def test_example3_rows_hold_the_paper_within_tolerance():
    rows = {name: (paper, ours, difference) for name, paper, ours, difference, _ in
            example3_rows()}
    assert rows["F_FB, eq. 45 literal (method='paper')"][2] < 1e-3
    assert rows['F_FF, eq. 48 with that F_FB'][2] < 2e-3
    key = "eig(A_o - B_o K), method='controllable' (paper column: eig of printed S_i)"
    assert rows[key][2] < 1e-8


def test_table_prints_both_columns():
    stream = io.StringIO()
    print_table('t', [('X', np.eye(2), np.eye(2) * 2, 1.0, False)], stream=stream)
    text = stream.getvalue()
    assert 'paper' in text and '| ours' in text and '2.0000' in text
