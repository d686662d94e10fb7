"""The paper's own figures (tabulated in ``scenarios/wagon-data.md``, "The paper's results, to
compare with"), for the report. VAMPIRE = simulated; inverse = the paper's prediction. Forces in kN."""

CASE1 = {"wr": {"vampire": (97.5, 166.4), "inverse": (97.0, 163.4)}, "max_error": 0.018}
CASE2 = {"ps": {"vampire": (103.0, 141.0), "inverse": (100.0, 144.4)},
         "wr": {"vampire": (89.0, 165.7), "inverse": (92.5, 163.8)}, "max_error": 0.039}
TABLE1 = {
    "speeds_kmh": [10, 20, 30, 40, 50, 60, 70, 80],
    "sim_wu_pct": [7.4, 17.4, 21.8, 26.4, 34.2, 29.6, 52.5, 93.7],
    "pred_wu_pct": [9.1, 20.0, 26.4, 27.8, 33.8, 31.6, 48.1, 87.9],
    "error_pct": [-23, -15, -21, -5.3, 1.2, -6.7, 8.3, 6.1],
    "error_avg_pct": -6.9,
}
