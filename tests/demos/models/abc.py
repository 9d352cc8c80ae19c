"""AUTO-07p demo ``abc``: the A -> B -> C reaction in a CSTR (3 states, 5 parameters).

Equations (auto-07p/auto-07p, demos/abc/abc.f90, FUNC), with PAR(1..5) = D (Damkoehler number),
ALPHA, BETA, B, S:

    x1' = -x1 + D (1 - x1) exp(x3)
    x2' = -x2 + D exp(x3) ((1 - x1) - S x2)
    x3' = -x3 - BETA x3 + D B exp(x3) ((1 - x1) + ALPHA S x2)

Datum values are the demo's starting data (STPNT): D = 0, ALPHA = 1, BETA = 1.55, B = 8, S = 0.04,
x = 0. The demo continues D: the equilibria with four Hopf points (c.abc.1), then the periodic
families from each (c.abc.2), which join the Hopf points in pairs and carry three folds.
"""

import casadi as ca

from flutter_casadi import Model


def abc() -> Model:
    def rhs(y, p):
        x1, x2, x3 = y[0], y[1], y[2]
        rate = p["D"] * ca.exp(x3)
        return [
            -x1 + rate * (1 - x1),
            -x2 + rate * ((1 - x1) - p["S"] * x2),
            -x3 - p["BETA"] * x3 + p["B"] * rate * ((1 - x1) + p["ALPHA"] * p["S"] * x2),
        ]

    return Model(
        name="abc",
        states=["x1", "x2", "x3"],
        params={"D": 0.0, "ALPHA": 1.0, "BETA": 1.55, "B": 8.0, "S": 0.04},
        rhs=rhs,
        description="AUTO-07p demo abc: A -> B -> C reaction",
    )
