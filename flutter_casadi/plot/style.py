"""The paper's Table 3 plot conventions, in one place.

Stable equilibria solid green, unstable equilibria dashed magenta, stable periodic solid blue,
unstable periodic dotted red; Hopf hollow square, branch point black star, fold black circle,
homoclinic black triangle, torus hollow circle. Periodic branches: max thick, min thin.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # files only: no display is assumed anywhere

BRANCH_LINES = {
    ("equilibrium", True): {"color": "green", "linestyle": "-", "linewidth": 1.6},
    ("equilibrium", False): {"color": "magenta", "linestyle": "--", "linewidth": 1.2},
    ("periodic", True): {"color": "blue", "linestyle": "-", "linewidth": 1.6},
    ("periodic", False): {"color": "red", "linestyle": ":", "linewidth": 1.6},
}
# two-parameter curves of bifurcations (not in Table 3): one colour per curve type
CURVE_LINES = {
    "HB": {"color": "black", "linestyle": "-", "linewidth": 1.4},
    "LP": {"color": "tab:orange", "linestyle": "--", "linewidth": 1.4},
    "BP": {"color": "tab:red", "linestyle": "--", "linewidth": 1.4},
    "LPC": {"color": "tab:blue", "linestyle": "-.", "linewidth": 1.4},
    "PD": {"color": "tab:purple", "linestyle": ":", "linewidth": 1.4},
    "NS": {"color": "tab:brown", "linestyle": "-", "linewidth": 1.0},
    "HOM": {"color": "gray", "linestyle": "--", "linewidth": 1.2},
}
NEUTRAL_SADDLE_LINE = {"linestyle": ":", "color": "gray"}
MIN_LINEWIDTH_FACTOR = 0.4  # the minimum over a cycle is drawn thinner than the maximum

MARKERS = {
    "HB": {"marker": "s", "markerfacecolor": "none", "markeredgecolor": "black", "markersize": 7},
    "BP": {"marker": "*", "color": "black", "markersize": 10},
    "LP": {"marker": "o", "color": "black", "markersize": 5},
    "LPC": {"marker": "o", "color": "black", "markersize": 5},
    "HOM": {"marker": "^", "color": "black", "markersize": 7},
    "NS": {"marker": "o", "markerfacecolor": "none", "markeredgecolor": "black", "markersize": 7},
    "PD": {"marker": "D", "markerfacecolor": "none", "markeredgecolor": "black", "markersize": 6},
    "BPC": {"marker": "*", "markerfacecolor": "none", "markeredgecolor": "black", "markersize": 10},
    "UZ": {"marker": "x", "color": "black", "markersize": 6},
    "EP": {"marker": "|", "color": "gray", "markersize": 6},
    "LPNS": {"marker": "h", "markerfacecolor": "none", "markeredgecolor": "black", "markersize": 8},
}
DEADBAND_LINE = {"color": "gray", "linestyle": "-.", "linewidth": 0.8}
REGION_COLORS = {"stable": "#e8f5e9", "oscillatory": "#fde0dc", "divergence": "#e0e7fd",
                 "linearly unstable": "#d9d9d9"}  # fmt: skip
