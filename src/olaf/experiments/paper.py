"""The paper's simulation tables (Liu et al., "Interactive Robot Learning from Verbal Correction"),
so that a report can print each row beside the one it reproduces.

A method names its row with ``"paper": "<table>: <row>"`` (e.g. ``"I: OLAF (long feedback)"``).
Values are the paper's success rates in percent, mean and std over three seeds, as printed. The
paper scores each cell by its best checkpoint (50 trials every 100 of 1000 epochs), with M = 50
human demos, N = 100 interaction episodes (Sec. V-A; its Table VII says 50), GPT-4 as the critic and
people's corrections; a report says so beside them.
"""

from __future__ import annotations

from olaf.errors import OlafError

PAPER_TASKS = ("can", "threading", "square", "coffee")

# row id -> task -> (mean %, std %)
PAPER_ROWS: dict[str, dict[str, tuple[float, float]]] = {
    # Table I: verbal correction only
    "I: BC (self-imitation)": {"can": (73.6, 4.5), "threading": (53.3, 3.8), "square": (41.0, 2.2),
                               "coffee": (16.0, 2.8)},
    "I: OLAF (no feedback)": {"can": (81.3, 3.4), "threading": (51.0, 0.8), "square": (44.0, 7.2),
                              "coffee": (45.3, 2.5)},
    "I: OLAF (short feedback)": {"can": (82.6, 1.9), "threading": (51.0, 1.4), "square": (48.7, 1.2),
                                 "coffee": (47.3, 1.9)},
    "I: OLAF (long feedback)": {"can": (84.6, 3.1), "threading": (60.5, 2.5), "square": (59.0, 7.1),
                                "coffee": (51.0, 1.4)},
    # Table II: verbal correction and intervention
    "II: BC (self-imitation)": {"can": (95.3, 3.1), "threading": (84.4, 6.2), "square": (66.6, 2.3),
                                "coffee": (78.8, 1.7)},
    "II: OLAF": {"can": (97.0, 1.4), "threading": (86.5, 1.8), "square": (76.3, 3.5), "coffee": (84.0, 2.8)},
    "II: HG-DAgger": {"can": (95.4, 1.4), "threading": (75.0, 2.5), "square": (72.1, 4.0), "coffee": (75.4, 3.8)},
    "II: IWR": {"can": (94.6, 2.0), "threading": (86.7, 2.9), "square": (78.8, 2.7), "coffee": (85.8, 2.0)},
    "II: Sirius": {"can": (95.0, 3.8), "threading": (87.8, 3.6), "square": (80.4, 2.0), "coffee": (86.3, 3.0)},
    "II: OLAF + Sirius": {"can": (95.0, 1.3), "threading": (88.3, 1.4), "square": (82.1, 0.7),
                          "coffee": (87.9, 0.7)},
    # Table IV: action proposal methods, Square only, two settings
    "IV: BC (verbal only)": {"square": (41.0, 2.2)},
    "IV: LLM gives actions (verbal only)": {"square": (49.3, 1.2)},
    "IV: LLM edits actions (verbal only)": {"square": (52.0, 2.8)},
    "IV: Onedim actions (verbal only)": {"square": (54.0, 3.5)},
    "IV: Onedim + original (verbal only)": {"square": (59.0, 7.1)},
    "IV: BC (verbal and intervention)": {"square": (66.6, 2.3)},
    "IV: LLM gives actions (verbal and intervention)": {"square": (65.2, 4.2)},
    "IV: LLM edits actions (verbal and intervention)": {"square": (70.7, 4.6)},
    "IV: Onedim actions (verbal and intervention)": {"square": (62.0, 3.5)},
    "IV: Onedim + original (verbal and intervention)": {"square": (76.3, 3.5)},
    # Table V: Basic vs Full relabeling, Square only
    "V: Basic (verbal only)": {"square": (59.0, 7.1)},
    "V: Full (verbal only)": {"square": (60.7, 6.1)},
    "V: Basic (verbal and intervention)": {"square": (76.3, 3.5)},
    "V: Full (verbal and intervention)": {"square": (78.0, 3.5)},
}

PAPER_PROTOCOL = ("theirs: best of 10 checkpoints, 50 trials each (the same trials choose and score it), "
                  "mean ± std over 3 seeds; M = 50 human demos, N = 100 episodes of people's corrections, GPT-4 as "
                  "the critic, the transformer policy on images")


def check_paper_row(row: str) -> None:
    """``row`` is empty (no paper row) or one of :data:`PAPER_ROWS`."""
    if row and row not in PAPER_ROWS:
        tables = sorted({r.split(":")[0] for r in PAPER_ROWS})
        near = [r for r in PAPER_ROWS if r.split(": ", 1)[0] == row.split(":")[0].strip()]
        raise OlafError(f"paper row {row!r} is not one of the paper's rows (tables {', '.join(tables)}); "
                        + (f"that table has: {'; '.join(near)}" if near else "write it as '<table>: <row>'"))


def paper_value(row: str, task: str) -> tuple[float, float] | None:
    """The paper's (mean, std) in percent for ``row`` on ``task``; None where it has none."""
    return PAPER_ROWS.get(row, {}).get(task) if row else None
