"""Command lines: clear one-line errors on bad input, fast --help, and the camera report on real data."""
import os
import pickle
import subprocess
import sys

import pytest
import torch

from bedlamcc.cli import main as bedlamcc_main
from blade.cli import main as blade_main
from tests.helpers import requires_bpy


def test_misspelt_override_is_one_clear_line(capsys, tmp_path):
    code = bedlamcc_main(["generate", "--config", "quickstart", "--out", str(tmp_path / "d"),
                          "--set", "render.sampels=4"])
    err = capsys.readouterr().err
    assert code == 2
    assert "did you mean 'render.samples'" in err and "Traceback" not in err


def test_verify_of_a_non_dataset_fails_cleanly(capsys, tmp_path):
    assert bedlamcc_main(["verify", str(tmp_path)]) == 1
    assert "manifest.json not found" in capsys.readouterr().out


def test_the_dataset_folder_is_data_in_every_command(capsys, tmp_path):
    """bedlamcc's inspection commands take --data as blade's do; a bare folder still parses."""
    assert bedlamcc_main(["verify", "--data", str(tmp_path)]) == 1
    assert "manifest.json not found" in capsys.readouterr().out
    assert bedlamcc_main(["verify"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--data DIR is required" in err
    assert bedlamcc_main(["stats", "--data", str(tmp_path), str(tmp_path / "other"), "--out", str(tmp_path)]) == 2
    assert "two dataset folders given" in capsys.readouterr().err


def _parsers(build_parser):
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    return sub.choices


def test_one_meaning_per_flag():
    """--device defaults to auto wherever it exists; --workers counts processes and a command
    with dataloaders names them --loader-workers; train presets are listed by task."""
    from bedlamcc.cli import build_parser as bedlamcc_parser
    from blade.cli import build_parser as blade_parser

    for tool in (blade_parser, bedlamcc_parser):
        for name, parser in _parsers(tool).items():
            flags = {flag: action for action in parser._actions for flag in action.option_strings}
            if "--device" in flags:
                assert flags["--device"].default == "auto", name
            if "--loader-workers" in flags:
                assert flags["--workers"].dest == "loader_workers" and flags["--workers"].help == "==SUPPRESS==", name
            elif "--workers" in flags:
                assert "process" in flags["--workers"].help, name
    helps = {name: parser.format_help() for name, parser in _parsers(blade_parser).items()}
    assert "tz-cpu" in helps["train-tz"] and "pose-cpu" not in helps["train-tz"]
    assert "pose-cpu" in helps["train-pose"] and "tz-cpu" not in helps["train-pose"]
    assert {"eval-tz", "eval-pose", "evaluate", "predict"} <= {n for n, h in helps.items() if "--device" in h}


def test_solve_camera_rejects_an_unknown_tz_source(capsys, tmp_path):
    code = blade_main(["solve-camera", "--data", str(tmp_path), "--tz", "oracle"])
    assert code == 2
    assert "neither gt, noisy:S nor a F^Tz checkpoint" in capsys.readouterr().err


def test_solve_camera_needs_an_out_folder_without_a_checkpoint(capsys, tmp_path):
    assert blade_main(["solve-camera", "--data", str(tmp_path), "--tz", "gt"]) == 2
    assert "--out is required with --tz gt" in capsys.readouterr().err


def _write_bad_checkpoints(folder):
    """name -> (path, words the one-line message must contain)."""
    from blade.training.checkpoint import save_checkpoint
    from blade.tz.config import load_tz_config

    folder.mkdir()
    cases = {}

    def case(name, data, *words):
        path = folder / name
        if isinstance(data, bytes):
            path.write_bytes(data)
        elif data is not None:
            save_checkpoint(path, data)
        cases[name] = (path, words)

    case("random.pt", os.urandom(4096), "not a readable PyTorch checkpoint")
    case("empty.pt", b"", "empty file")
    case("notes.txt", b"step: 4\nthis is a text file\n", "not a readable PyTorch checkpoint")
    case("pickled.pt", pickle.dumps({"model": object}), "not a readable PyTorch checkpoint")
    case("tensor.pt", torch.zeros(3), "not a blade checkpoint", "Tensor")
    case("other.pt", {"weights": torch.zeros(3)}, "not a blade checkpoint", "weights")
    case("pose.pt", {"format_version": 2, "task": "pose", "step": 5, "model": {}, "config": {}},
         "'pose' checkpoint", "needs a 'tz' checkpoint")
    case("misfit.pt", {"task": "tz", "step": 1, "model": {"x": torch.zeros(1)},
                       "config": load_tz_config("tz-tiny").model_dump()}, "weights do not fit")
    case("truncated.pt", {"step": 1, "model": {"w": torch.zeros(1000)}, "config": {}})
    (folder / "truncated.pt").write_bytes((folder / "truncated.pt").read_bytes()[:3000])
    cases["truncated.pt"] = (folder / "truncated.pt", ("not a readable PyTorch checkpoint",))
    (folder / "run").mkdir()
    cases["folder"] = (folder / "run", ("is a folder",))
    cases["missing.pt"] = (folder / "missing.pt", ("no such checkpoint file",))
    return cases


@pytest.fixture(scope="module")
def bad_checkpoints(tmp_path_factory):
    return _write_bad_checkpoints(tmp_path_factory.mktemp("ckpt") / "bad")


BAD = ("random.pt", "empty.pt", "notes.txt", "pickled.pt", "tensor.pt", "other.pt", "pose.pt", "misfit.pt",
       "truncated.pt", "folder", "missing.pt")


@pytest.mark.parametrize("name", BAD)
@pytest.mark.parametrize("command", ["eval-tz", "solve-camera"])
def test_unusable_checkpoints_are_one_clear_line(bad_checkpoints, name, command, capsys, tmp_path):
    path, words = bad_checkpoints[name]
    args = (["eval-tz", "--checkpoint", str(path)] if command == "eval-tz" else ["solve-camera", "--tz", str(path)])
    assert blade_main(args + ["--data", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith(f"blade {command}: error: ") and str(path) in err
    for word in words:
        assert word in err, err


def test_another_tasks_checkpoint_fails_cleanly_in_a_real_process(bad_checkpoints, tmp_path):
    path, _ = bad_checkpoints["pose.pt"]
    result = subprocess.run([sys.executable, "-m", "blade.cli", "eval-tz", "--checkpoint", str(path),
                             "--data", str(tmp_path)], capture_output=True, text=True)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.strip().splitlines() == [
        f"blade eval-tz: error: {path} is a 'pose' checkpoint, but this command needs a 'tz' checkpoint"]


def test_help_imports_neither_torch_nor_transformers():
    code = ("import sys; from blade.cli import build_parser\n"
            "for argv in ([], ['train-tz'], ['eval-tz'], ['solve-camera']):\n"
            "    try: build_parser().parse_args(argv + ['--help'])\n"
            "    except SystemExit: pass\n"
            "heavy = sorted(m for m in ('torch', 'transformers', 'numpy', 'pydantic') if m in sys.modules)\n"
            "print('HEAVY', heavy)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "HEAVY []" in result.stdout


def test_help_shows_defaults_presets_and_the_version(capsys):
    from blade.cli import build_parser

    for argv, words in ((["train-tz"], ["(default: tz-cpu)", "tz-vits", "tz-tiny"]),
                        (["eval-tz"], ["--limit", "(default: test)", "RUN/eval/SPLIT-step_N"]),
                        (["solve-camera"], ["--limit", "(default: gt)"])):
        with pytest.raises(SystemExit):
            build_parser().parse_args(argv + ["--help"])
        out = capsys.readouterr().out
        assert all(word in out for word in words), out
        assert "--num-samples" not in out and "(default: None)" not in out
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--version"])
    assert capsys.readouterr().out.startswith("blade ")


def test_no_option_states_its_default_twice():
    """Help that names its own default is left as written; the formatter adds one otherwise, but
    never to an on/off flag (--no-flip-test would read "(default: True)")."""
    import argparse

    from bedlamcc.cli import build_parser as bedlamcc_parser
    from bedlamcc.cli_base import HelpFormatter
    from blade.cli import build_parser as blade_parser

    for program, parser in (("bedlamcc", bedlamcc_parser()), ("blade", blade_parser())):
        commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
        for name, command in commands.items():
            formatter = HelpFormatter(name)
            for action in command._actions:
                shown = formatter._get_help_string(action)
                assert shown.count("default:") <= 1, f"{program} {name} {action.option_strings}: {shown}"
                if isinstance(action, (argparse._StoreTrueAction, argparse._StoreFalseAction)):
                    assert "(default:" not in shown, f"{program} {name} {action.option_strings}: {shown}"


def test_console_scripts_answer_help():
    for module in ("bedlamcc.cli", "blade.cli"):
        result = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True, text=True)
        assert result.returncode == 0 and "usage" in result.stdout


@pytest.mark.render
@requires_bpy
def test_solve_camera_writes_its_report(tiny_dataset, tmp_path, capsys):
    out = tmp_path / "camera"
    assert blade_main(["solve-camera", "--data", str(tiny_dataset), "--split", "test", "--tz", "noisy:0.1",
                       "--limit", "2", "--out", str(out)]) == 0
    text = (out / "camera_report.md").read_text()
    for method in ("blade", "f5000", "zolly", "cliff"):
        assert f"| {method} |" in text
    assert (out / "camera_overlays.png").is_file()


@pytest.mark.parametrize("program", ["bedlamcc", "blade"])
def test_every_command_shows_examples_that_its_own_parser_accepts(program):
    """Each subcommand's --help ends with examples; every example parses (options and values exist)."""
    import shlex

    module = __import__(f"{program}.cli", fromlist=["build_parser", "EXAMPLES"])
    parser = module.build_parser()
    commands = parser._subparsers._group_actions[0].choices
    assert set(module.EXAMPLES) == set(commands)
    assert "`" not in parser.format_help() and not any("`" in sub.format_help() for sub in commands.values())
    for name, sub in commands.items():
        assert "examples:\n  " + module.EXAMPLES[name][0] in sub.format_help(), name
        for line in module.EXAMPLES[name]:
            words = shlex.split(line.replace("$SLURM_ARRAY_TASK_ID", "3"))
            words = words[:words.index(">")] if ">" in words else words  # a shell redirect
            assert words[0] == program and words[1] == name
            parser.parse_args(words[1:])
