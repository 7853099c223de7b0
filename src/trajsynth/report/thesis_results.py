"""The thesis's published figures (Tables 5-1 to 5-5 of "Generating Robotic Manipulation
Trajectories with Neural Networks"), quoted so the report can set ours beside them.

Row labels use our names for the gripper status (open / close / hold); the thesis writes
open / closed / holding.
"""

import pandas as pd

from ..data.records import GRIPPER_STATES

TABLE_5_1 = pd.DataFrame(
    [
        ["open (sampled)", 55.7, 44.1, 0.1, 0.73],
        ["close (sampled)", 7.6, 92.3, 0.1, 0.28],
        ["hold (sampled)", 0.0, 0.1, 99.9, 0.02],
        ["open (train)", 53.6, 46.4, 0.0, 1.66],
        ["close (train)", 8.4, 91.6, 0.0, 0.36],
        ["hold (train)", 0.0, 0.0, 100.0, 0.0],
        ["open (test)", 61.2, 38.8, 0.0, 1.65],
        ["close (test)", 4.2, 95.8, 0.0, 0.23],
        ["hold (test)", 0.0, 0.0, 100.0, 0.0],
    ],
    columns=["row", "pct_open", "pct_close", "pct_hold", "transitions"],
).set_index("row")

TABLE_5_2 = pd.DataFrame(
    [
        ["open (sampled)", 0.193, 0.971],
        ["close (sampled)", 0.156, 0.664],
        ["hold (sampled)", 0.198, 0.415],
        ["open (train)", 0.251, 1.42],
        ["close (train)", 0.200, 0.72],
        ["hold (train)", 0.157, 0.223],
        ["open (test)", 0.265, 2.65],
        ["close (test)", 0.223, 2.36],
        ["hold (test)", 0.150, 2.16],
    ],
    columns=["row", "translation_m", "rotation_rad"],
).set_index("row")

# DTW-MT and accuracy (DTW-MT < 10, a share here; the thesis prints percent)
TABLE_5_3 = pd.DataFrame(
    [["none", 10.7, 0.500], ["start_pose", 7.5, 0.626], ["embedding", 7.6, 0.653], ["full", 6.8, 0.767]],
    columns=["model", "dtw_mt", "accuracy"],
).set_index("model")

TABLE_5_4 = pd.DataFrame(
    [["nearest_neighbour", 9.2, 0.767], ["rnn_none", 15.3, 0.200], ["rnn_full", 11.4, 0.550]],
    columns=["model", "dtw_mt", "accuracy"],
).set_index("model")

TABLE_5_5 = pd.DataFrame(
    [
        ["chance", 0.49, 0.65, 0.49],
        ["nearest_neighbour", 0.17, 0.15, 0.26],
        ["rnn_none", 0.32, 0.55, 0.48],
        ["rnn_full", 0.18, 0.27, 0.16],
    ],
    columns=["model", *GRIPPER_STATES],
).set_index("model")

TABLES = {
    "table_5_1": TABLE_5_1,
    "table_5_2": TABLE_5_2,
    "table_5_3": TABLE_5_3,
    "table_5_4": TABLE_5_4,
    "table_5_5": TABLE_5_5,
}
