"""The numbers printed in the paper's Examples 1-3, as fresh arrays.

Printed values are kept exactly as printed, except where NOTES.md shows the
labels are swapped; each such place says so. Functions return new arrays on
each call, so callers may modify them.
"""

from types import SimpleNamespace

import numpy as np

__all__ = ['example1_jet', 'example2_armax', 'example3_robot']


def example1_jet() -> SimpleNamespace:
    """Example 1: the jet at Mach 0.8, 40,000 ft (Stevens and Lewis, 2003).

    Attributes: ``A, B, C`` (continuous time), ``eigenvalues`` (the exact
    desired set), ``eigenvalues_printed`` (as printed, rounded), ``V`` (the
    printed eigenvectors, one column per printed eigenvalue), ``S1, S2``,
    ``A_o, B_o`` and ``L_o`` as printed.
    """
    return SimpleNamespace(
        A=np.array([[-0.8307, 2.4626, -1.2339, -1.6184],
                    [0.2426, -2.2210, 1.6156, -0.8875],
                    [0.1925, 0.7818, -1.8056, -0.5714],
                    [-0.3678, -0.7244, 3.0466, -3.1428]]),
        B=np.array([[1.2462, 0.9837], [0.6972, 0.3929], [0.5485, 0.3379], [1.4538, 0.2110]]),
        C=np.array([[0.2857, 0.8338, 0.5075, -0.4782],
                    [0.9046, -0.1944, -0.7934, 0.2872]]),
        eigenvalues=np.array([-40.0, -10.0, -3.0, -2.0]),
        eigenvalues_printed=np.array([-40.00, -9.99, -3.00, -2.01]),
        V=np.array([[-0.0862, 0.2002, -0.2782, -0.2860],
                    [0.4685, -0.5874, 0.6273, 0.6289],
                    [0.1260, 0.0953, -0.2213, -0.2322],
                    [0.8702, -0.7783, 0.6929, 0.6847]]),
        # S_1 holds the roots {-10, -2} (columns 2 and 4 of V), S_2 {-40, -3} (1 and 3).
        groups=((1, 3), (0, 2)),
        S1=np.array([[-0.9215, -28.4744], [0.3439, -11.0785]]),
        S2=np.array([[-44.9882, -3.6255], [57.7706, 1.9882]]),
        A_o=np.array([[0.0, 0.0, -23.4627, 22.3872],
                      [0.0, 0.0, -26.8259, 25.3165],
                      [1.0, 0.0, -16.5390, 9.6207],
                      [0.0, 1.0, -17.1067, 8.5389]]),
        B_o=np.array([[-1.4890, 5.0156], [-1.5036, 6.0537], [0.5205, 0.6792],
                      [0.9741, 0.6060]]),
        L_o=np.array([[7.7248, -34.2110], [-42.1855, 130.1446], [0.6849, -8.9148],
                      [-24.1563, 46.3150]]),
    )


def example2_armax() -> SimpleNamespace:
    """Example 2: the 2x2 ARMAX process, true and printed estimated coefficients.

    Arrays have shape ``(2, 2, 2)`` with index 0 the ``q^-1`` coefficient.
    ``D_hat`` is as printed, with ``D_1(2,2) = +0.9205`` (the true value is
    -0.9, see NOTES.md).
    """
    return SimpleNamespace(
        A=np.array([[[0.5, -0.4], [0.3, -0.6]], [[-0.1, -0.3], [0.2, 0.3]]]),
        B=np.array([[[-0.1, -0.9], [0.2, 0.3]], [[-0.8, -0.3], [0.1, 0.7]]]),
        D=np.array([[[0.7, 0.2], [0.3, -0.9]], [[0.3, 0.4], [-0.5, 0.7]]]),
        A_hat=np.array([[[0.4932, -0.4055], [0.2963, -0.6029]],
                        [[-0.1022, -0.2968], [0.1975, 0.3040]]]),
        B_hat=np.array([[[-0.1056, -0.8996], [0.1954, 0.3014]],
                        [[-0.8017, -0.2929], [0.1015, 0.7053]]]),
        D_hat=np.array([[[0.7225, 0.1946], [0.3023, 0.9205]],
                        [[0.3202, 0.4200], [-0.4972, 0.7518]]]),
        snr_db=20.0,
        samples=1000,
    )


def example3_robot() -> SimpleNamespace:
    """Example 3: the two-link robot (Hendricks, Jannerup and Sorensen, 2008), T = 0.05 s.

    ``delta`` holds the printed ``Delta(z)`` coefficients (leading 1 first),
    ``N`` the numerator matrices ``N_1 .. N_4``. The estimated coefficients
    are relabelled as NOTES.md shows: the printed "A_2" is the ``q^-1``
    coefficient, so ``A_hat[0]`` is the printed ``A_2`` (likewise B, D).
    """
    return SimpleNamespace(
        sample_time=0.05,
        delta=np.array([1.0, -3.135, 3.67, -1.901, 0.3679]),
        N=np.array([[[0.1348, 0.0577], [0.1298, 0.0817]],
                    [[-0.3078, -0.1368], [-0.2998, -0.1928]],
                    [[0.2331, 0.1075], [0.2293, 0.1506]],
                    [[-0.0585, -0.0280], [-0.0581, -0.0389]]]),
        S1=np.array([[11.0266, -8.1373], [14.5933, -10.8266]]),
        S2=np.array([[-1.5329, -0.4294], [1.0802, -0.1671]]),
        eigenvalues=np.array([0.9, -0.7, -0.9, -0.8]),
        A_hat=np.array([[[-1.6639, 0.2385], [-0.0561, -1.4708]],
                        [[0.6676, -0.1747], [0.0371, 0.5414]]]),
        B_hat=np.array([[[0.1348, 0.0577], [0.1298, 0.0817]],
                        [[-0.0786, -0.0324], [-0.0914, -0.0601]]]),
        D_hat=np.array([[[-0.1423, 0.0037], [0.0306, -0.0537]],
                        [[0.0050, -0.0001], [-0.0024, -0.0006]]]),
        L_o=np.array([[-0.6626, 0.1746], [-0.0395, -0.5420], [1.5216, -0.2348],
                      [0.0867, 1.4171]]),
        F_FB=np.array([[-0.5080, 0.5648, 2.5564, 0.3220],
                       [1.0988, -0.6095, 1.6336, 2.0783]]),
        F_FF=np.array([[5.2476, -1.8459], [-4.1446, 8.9198]]),
    )
