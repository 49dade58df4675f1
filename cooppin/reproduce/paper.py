"""What the paper says: its cases, controllers, Tables 1 and 2, and the names the reproduction shows them by."""

from __future__ import annotations

#: The paper's two cases and the first figure number of each.
CASES = ("1", "2")
#: The paper's three controllers, in its legend order: linear PID (28), nonlinear PID (63), Chebyshev NN (94).
PAPER_CONTROLLERS = ("pid", "npid", "cnn")
FIRST_FIGURE = {"1": 4, "2": 12}
#: The project's duration [s]; the paper does not state one (docs/design.md).
DEFAULT_DURATION = 6.0
METRICS = ("ISE", "IAE", "ITAE")

#: Display names, with the equation of each control law.
LABELS = {"pid": "linear PID (28)", "npid": "nonlinear PID (63)", "cnn": "Chebyshev NN (94)"}

#: Table 2 of the paper (it follows the Case 2 text).
PAPER_TABLE2: dict[str, dict[str, float]] = {
    "pid": {"ISE": 0.006854, "IAE": 0.1952, "ITAE": 0.5843},
    "npid": {"ISE": 1.654e-5, "IAE": 0.009621, "ITAE": 0.0187},
    "cnn": {"ISE": 7.68e-7, "IAE": 0.001887, "ITAE": 0.005779},
}
#: The case whose numbers the paper's Table 2 gives.
PAPER_TABLE2_CASE = "2"

#: Table 1 of the paper: adjustable parameters, with the shapes the paper gives (None: not given).
PAPER_TABLE1: dict[str, tuple[tuple[str, str | None], ...]] = {
    "pid": (("kappa_p", "diag 3"), ("kappa_I", "diag 3"), ("kappa_d", "diag 3"), ("K_I", "diag 6")),
    "npid": (("kbar_p", "diag 3"), ("kbar_I", "diag 3"), ("kbar_d", "diag 3"), ("K_I", "diag 6"),
             ("k_0", "diag 3"), ("k_1", "diag 3")),
    "cnn": (("Lambda", None), ("K_D", None), ("K_I", None), ("Q_M", "126x126"), ("Q_C", "234x234"),
            ("Q_G", "42x42"), ("Q_tau", "42x42")),
}
#: The key of a scenario's ``[controllers.NAME]`` table (and of ``Controller.parameters()``) that holds
#: each of the paper's Table 1 parameters.
SCENARIO_KEYS: dict[str, dict[str, str]] = {
    "pid": {"kappa_p": "kp", "kappa_I": "ki", "kappa_d": "kd", "K_I": "force_ki"},
    "npid": {"kbar_p": "kp", "kbar_I": "ki", "kbar_d": "kd", "K_I": "force_ki", "k_0": "k0", "k_1": "k1"},
    "cnn": {"Lambda": "lam", "K_D": "kd", "K_I": "force_ki", "Q_M": "q_m", "Q_C": "q_c", "Q_G": "q_g",
            "Q_tau": "q_tau"},
}
#: Scalars the paper's values fix: Section 5 gives every PID/NPID gain as a diagonal; for the
#: CNN it gives the Q shapes only (full or diagonal is not said) and no size for Lambda, K_D, K_I.
PAPER_COUNT = {
    "pid": "15 (diagonals of Sec. 5)",
    "npid": "21 (diagonals of Sec. 5)",
    "cnn": "not stated (Q_M..Q_tau: 74,160 entries as full matrices, 444 as diagonals; "
           "Lambda, K_D, K_I sizes not given)",
}
