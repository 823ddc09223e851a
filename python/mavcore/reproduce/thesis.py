"""The thesis' own numbers (Loianno 2014) for the tables whose area reports do not carry
them already (Tables 3.3, 3.5 and 3.6 are in :mod:`mavcore.slam.cooperative` and
:mod:`mavcore.supervisor.scenarios`, beside ours in those tables)."""

from __future__ import annotations

from collections.abc import Mapping

from mavcore.report import TableData, format_value

#: Table 3.1: RMSE of the translational RPE (m/s), RGB only and RGB+Depth.
TABLE_3_1 = {
    ("fr1/xyz", "mixed"): (0.095986, 0.037778),
    ("fr1/floor", "mixed"): (0.144712, 0.049756),
    ("fr2/xyz", "mixed"): (0.078383, 0.011542),
    ("fr3/nostruct/text", "near"): (0.138694, 0.027775),
    ("fr3/nostruct/text", "far"): (0.107612, 0.028689),
    ("fr3/struct/text", "near"): (0.254303, 0.023267),
    ("fr3/struct/text", "far"): (0.120925, 0.017481),
}
TABLE_3_1_IMPROVEMENT_PCT = 75.0

#: Table 3.2: RMSE of the ATE (m): depth at the first frame, every frame, RGBD-SLAM [39].
TABLE_3_2 = {
    ("fr1/xyz", "mixed"): (0.031556, 0.026185, 0.013473),
    ("fr1/floor", "mixed"): (0.035546, 0.02561, 0.035169),
    ("fr2/xyz", "mixed"): (0.029919, 0.027226, 0.026112),
    ("fr3/nostruct/text", "near"): (0.032, 0.028351, 0.087121),
    ("fr3/nostruct/text", "far"): (0.060984, 0.025456, 0.014108),
    ("fr3/struct/text", "near"): (0.024541, 0.022574, 0.034389),
    ("fr3/struct/text", "far"): (0.064303, 0.014131, 0.013496),
}
TABLE_3_2_IMPROVEMENT_PCT = 30.0
#: Table 3.3's stated average improvement of continuous depth (%), and the text's
#: "average RMSE error for both vehicles is about 0.07 m".
TABLE_3_3_IMPROVEMENT_PCT = 20.0
TABLE_3_3_AVERAGE_ATE_M = 0.07

#: Tables 4.1-4.3: average error norm (m) per time law.
LAWS = ("trapezoidal", "cubic", "quintic")
TABLE_4_1 = {"vision": (0.0676, 0.0671, 0.0665), "pareto": (0.0568, 0.0586, 0.0549)}
TABLE_4_2 = {"vision": (0.0770, 0.0769, 0.0760), "pareto": (0.0574, 0.0544, 0.0497)}
TABLE_4_3 = {"pareto": (0.0574, 0.0544, 0.0497), "sckf": (0.0799, 0.0798, 0.0792)}
#: The text: "the proposed problem formulation is able to reduce the error norm of about 30%".
TABLE_4_3_IMPROVEMENT_PCT = 30.0
#: Table 4.4: computational time (ms) on an Intel Core i2 and an Intel Core i7.
TABLE_4_4 = {"pareto": (2.3, 1.6), "sckf": (0.4, 0.18)}

#: Section 2.3: the cruise speed drops to "about 1 m/s" in the narrow parts (Figs 2.9, 2.11).
NARROW_SPEED_MPS = 1.0


def _cells(values: tuple[float, ...]) -> list[str]:
    return [format_value(v, ".6g") for v in values]


def table_3_1() -> TableData:
    rows = [[d, dist, *_cells(v)] for (d, dist), v in TABLE_3_1.items()]
    rows.append(["avg. improvement", "", "-", f"{TABLE_3_1_IMPROVEMENT_PCT:.0f}%"])
    return TableData(
        "thesis_3_1",
        "Thesis Table 3.1: RMSE of the translational RPE (m/s), TUM RGB-D",
        ["dataset", "distance", "RGB", "RGB+Depth"],
        rows,
    )


def table_3_2() -> TableData:
    rows = [[d, dist, *_cells(v)] for (d, dist), v in TABLE_3_2.items()]
    rows.append(["avg. improvement", "", "-", f"{TABLE_3_2_IMPROVEMENT_PCT:.0f}%", "-"])
    return TableData(
        "thesis_3_2",
        "Thesis Table 3.2: RMSE of the ATE (m), TUM RGB-D",
        ["dataset", "distance", "RGB+D 1 fr.", "RGB+Depth", "RGBD-SLAM"],
        rows,
    )


def _law_table(name: str, title: str, table: Mapping[str, tuple[float, ...]]) -> TableData:
    labels = {"vision": "Vision error [m]", "pareto": "Estimation error [m]"}
    if "sckf" in table:
        labels = {"pareto": "Proposed method [m]", "sckf": "Sto. Clo. KF [m]"}
    rows = [[labels[k], *_cells(v)] for k, v in table.items()]
    return TableData(
        name, title, ["Case", "Trapez. velocity", "Cubic poly", "5th order poly"], rows
    )


def table_4_1() -> TableData:
    return _law_table("thesis_4_1", "Thesis Table 4.1: average error norm, synchronous", TABLE_4_1)


def table_4_2() -> TableData:
    return _law_table("thesis_4_2", "Thesis Table 4.2: average error norm, asynchronous", TABLE_4_2)


def table_4_3() -> TableData:
    return _law_table("thesis_4_3", "Thesis Table 4.3: Pareto against SC-KF", TABLE_4_3)


def table_4_4() -> TableData:
    rows = [
        ["Proposed method [ms]", *_cells(TABLE_4_4["pareto"])],
        ["Sto. Clo. KF [ms]", *_cells(TABLE_4_4["sckf"])],
    ]
    return TableData(
        "thesis_4_4",
        "Thesis Table 4.4: computational time",
        ["Case", "Intel Core i2", "Intel Core i7"],
        rows,
    )
