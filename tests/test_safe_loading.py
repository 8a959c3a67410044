"""Nothing a user's file holds is ever executed: checkpoints load with ``weights_only``, npz
files without pickles, YAML with a safe loader. Each file below carries a payload that would
create a marker file if unpickled or constructed; the command refuses it and no marker appears.
(Flat tar member names: ``tests/test_shards.py::test_member_outside_its_folder_is_refused``.)"""
import numpy as np
import torch

from bedlamcc.cli import main as bedlamcc_main
from blade.cli import main as blade_main
from tests.helpers import write_fake_dataset


class Payload:
    """Unpickling this opens (creates) ``marker``."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return open, (self.marker, "w")


def test_a_checkpoint_with_a_pickle_payload_is_refused(tmp_path, capsys):
    marker, path = tmp_path / "ran", tmp_path / "evil.pt"
    torch.save({"format_version": 2, "task": "tz", "step": 1, "model": Payload(marker), "config": {}}, path)
    assert blade_main(["eval-tz", "--checkpoint", str(path), "--data", str(tmp_path)]) == 2
    assert "not a readable PyTorch checkpoint" in capsys.readouterr().err
    assert not marker.exists()


def test_a_config_with_a_python_tag_is_refused(tmp_path, capsys):
    marker, path = tmp_path / "ran", tmp_path / "evil.yaml"
    path.write_text(f"name: !!python/object/apply:builtins.open [{str(marker)!r}, w]\n")
    code = bedlamcc_main(["generate", "--config", str(path), "--out", str(tmp_path / "out")])
    assert code == 2 and "not valid YAML" in capsys.readouterr().err
    assert not marker.exists()


def test_a_topology_with_a_pickled_array_is_refused(tmp_path, capsys):
    marker = tmp_path / "ran"
    folder = write_fake_dataset(tmp_path / "data")
    payload = np.empty(1, dtype=object)
    payload[0] = Payload(marker)
    np.savez(folder / "topology.npz", faces=payload, vertex_part=np.zeros(50, np.uint8))
    assert bedlamcc_main(["verify", str(folder)]) == 1
    assert "not a topology file" in capsys.readouterr().out
    assert not marker.exists()
