"""Report writing: numbers for people (never 1.041e-17), one folder per checkpoint, all files listed."""
import json
import math

import numpy as np
import pytest

from blade.report import ReportWriter, default_report_dir, fmt, markdown_table


@pytest.mark.parametrize("value, text", [(1.041e-17, "0"), (-3e-12, "0"), (0.0, "0"), (7, "7"),
                                         (0.123456, "0.1235"), (1.5, "1.5"), (2.0, "2"), (12.3456, "12.35"),
                                         (12345.6, "12346"), (-0.0004567, "-0.0004567"), (None, "–"),
                                         (math.nan, "–"), (np.float32(0.25), "0.25"), ("abc", "abc")])
def test_fmt(value, text):
    assert fmt(value) == text


def test_fmt_digits_and_no_exponents():
    assert fmt(2.0399999618530273, 6) == "2.04"
    for x in np.geomspace(1e-8, 1e8, 50):
        assert "e" not in fmt(x) and "e" not in fmt(-x)


def test_markdown_table_formats_numbers_only():
    table = markdown_table(["band", "n", "E"], [["0.3-0.6", 12, 1e-20], ["all", 3, 0.0123456]])
    assert table.splitlines() == ["| band | n | E |", "|---|---|---|", "| 0.3-0.6 | 12 | 0 |", "| all | 3 | 0.01235 |"]


def test_report_writer_lists_its_files(tmp_path):
    writer = ReportWriter(tmp_path / "r")
    writer.json("a.json", {"x": math.nan, "y": [1.5]})
    writer.csv("b.csv", ["key", "v"], [["k", 1e-12], ["l", 0.333333333]])
    writer.markdown("c.md", "# hi")
    assert [p.name for p in writer.paths] == ["a.json", "b.csv", "c.md"]
    assert json.loads((tmp_path / "r" / "a.json").read_text()) == {"x": None, "y": [1.5]}
    assert (tmp_path / "r" / "b.csv").read_text().splitlines() == ["key,v", "k,0", "l,0.333333"]


def test_default_report_dir_is_per_checkpoint_in_its_run(tmp_path):
    ckpt = tmp_path / "run" / "checkpoints" / "step_00000100.pt"
    assert default_report_dir(ckpt, "eval", "test") == (tmp_path / "run" / "eval" / "test-step_00000100").resolve()
    assert default_report_dir(ckpt, "camera", "val", 5).name == "val-step_00000100-first5"
    assert default_report_dir(tmp_path / "loose.pt", "eval", "test").parent == (tmp_path / "eval").resolve()


def test_demote_headings_leaves_code_alone():
    from blade.report import demote_headings

    text = "# Title\n\ntext\n```\n# not a heading\n```\n## Sub\n"
    assert demote_headings(text, 2) == "### Title\n\ntext\n```\n# not a heading\n```\n#### Sub\n"


def test_demo_report_headings_nest(tmp_path):
    """One H1, and no heading more than one level below the one before it."""
    import re
    from types import SimpleNamespace

    from blade.demo import write_summary

    for folder in ("camera", "eval_tz", "evaluate"):
        (tmp_path / folder).mkdir()
    (tmp_path / "camera" / "camera_report.md").write_text("# Camera solving (2 samples)\n\n| a |\n")
    (tmp_path / "eval_tz" / "tz_eval.md").write_text("# F^Tz on split `test`\n\n| b |\n")
    (tmp_path / "evaluate" / "table.md").write_text("# End-to-end evaluation\n\n## Means\n\n| c |\n")
    text = write_summary(tmp_path, SimpleNamespace(text=lambda: "checked 1 shard(s): OK")).read_text()
    levels = [len(m) for m in re.findall(r"^(#+) ", text, flags=re.M)]
    assert levels.count(1) == 1 and levels[0] == 1
    assert all(b - a <= 1 for a, b in zip(levels, levels[1:])), levels
    assert "### Camera solving" in text and "### F^Tz on split" in text
    assert "### End-to-end evaluation" in text and "#### Means" in text
