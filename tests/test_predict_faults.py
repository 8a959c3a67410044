"""Bad photos in ``blade predict``: decompression bombs, empty and cut-short files, each one line
naming the file, never a traceback; a folder of 1,000 photos with bad ones in the middle does
every good one and writes its summary. No networks here (a stand-in predictor): the real
predictor's path is covered by tests/test_predict.py."""
import json
import struct
import zlib
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image

from blade.wild import run as predict_run
from blade.wild.images import MAX_PIXELS, ImageInputError, read_mask, read_photo


def png_header_only(path: Path, width: int, height: int) -> Path:
    """A PNG whose header claims ``width`` x ``height`` px and which holds no pixel data: what a
    decompression bomb looks like to a reader before it decodes."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IEND", b""))
    return path


def bad_photos(folder: Path) -> dict[str, str]:
    """Bad files written into ``folder``: name -> what their one line must say."""
    png_header_only(folder / "bomb.png", 20_000, 20_000)  # over PIL's own limit
    png_header_only(folder / "scan.png", 11_000, 11_000)  # over ours, under PIL's
    (folder / "empty.jpg").write_bytes(b"")
    jpeg = folder / "cut.jpg"
    Image.fromarray(np.random.default_rng(0).integers(0, 255, (256, 256, 3), np.uint8)).save(jpeg, quality=95)
    jpeg.write_bytes(jpeg.read_bytes()[:3000])
    png = folder / "cut.png"
    Image.fromarray(np.random.default_rng(1).integers(0, 255, (256, 256, 3), np.uint8)).save(png)
    png.write_bytes(png.read_bytes()[:3000])
    (folder / "notes.png").write_text("not an image")
    return {"bomb.png": "over the 120 megapixels", "scan.png": "11000x11000 px, over the 120 megapixels",
            "empty.jpg": "empty file (0 bytes)", "cut.jpg": "(cut short)", "cut.png": "not a readable image",
            "notes.png": "not a readable image"}


def test_each_bad_photo_is_an_input_error_naming_the_file(tmp_path):
    assert MAX_PIXELS < 2 * Image.MAX_IMAGE_PIXELS  # ours decides before PIL raises (at twice its limit)
    for name, phrase in bad_photos(tmp_path).items():
        with pytest.raises(ImageInputError) as caught:
            read_photo(tmp_path / name)
        assert str(caught.value).startswith(str(tmp_path / name)) and phrase in str(caught.value), name
        assert "\n" not in str(caught.value)
    with pytest.raises(ImageInputError, match="empty.jpg: empty file.*mask image"):
        read_mask(tmp_path / "empty.jpg", (10, 10))


class StandIn:
    """A predictor that 'predicts' every readable photo; no networks."""

    tz_path = pose_path = Path("stand-in.pt")

    def predict(self, photo, mask=None):
        return SimpleNamespace(name=photo.name, warnings=[], failed_checks=[],
                               summary_line=lambda: f"{photo.name}: done")


def test_a_thousand_photos_with_bad_ones_in_the_middle_do_all_the_good_ones(tmp_path, monkeypatch, capsys):
    folder = tmp_path / "photos"
    folder.mkdir()
    tiny = Image.fromarray(np.full((8, 8, 3), 128, np.uint8))
    for i in range(1000):
        tiny.save(folder / f"p{i:04d}.png")
    phrases = bad_photos(folder)
    for name in list(phrases):  # sorted into the middle of the folder
        (folder / name).rename(folder / f"p0500_{name}")
    written, sheets = [], []
    monkeypatch.setattr(predict_run, "write_prediction", lambda prediction, photo, out: written.append(prediction.name))
    monkeypatch.setattr(predict_run, "contact_sheet", lambda items, path: sheets.append(len(items)))
    code = predict_run.predict_photos([str(folder)], tmp_path / "out", predictor=StandIn())
    err = capsys.readouterr().err
    assert code == 1 and "Traceback" not in err
    lines = [line for line in err.splitlines() if line.startswith("blade predict:")]
    assert len(lines) == len(phrases)
    for name, phrase in phrases.items():
        assert sum(f"p0500_{name}" in line and phrase in line for line in lines) == 1, name
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert len(summary["done"]) == len(written) == 1000 and len(summary["failed"]) == len(phrases)
    assert sheets == [predict_run.SHEET_SIZE]  # the contact sheet holds the first ones, not all


def test_a_photo_that_breaks_the_predictor_is_one_line_and_the_batch_goes_on(tmp_path, monkeypatch, capsys):
    folder = tmp_path / "photos"
    folder.mkdir()
    for name in ("a", "b", "c"):
        Image.fromarray(np.zeros((8, 8, 3), np.uint8)).save(folder / f"{name}.png")

    class Breaks(StandIn):
        def predict(self, photo, mask=None):
            if photo.name == "b":
                raise np.linalg.LinAlgError("singular matrix")
            return super().predict(photo, mask)

    monkeypatch.setattr(predict_run, "write_prediction", lambda *a: None)
    monkeypatch.setattr(predict_run, "contact_sheet", lambda *a: None)
    assert predict_run.predict_photos([str(folder)], tmp_path / "out", predictor=Breaks()) == 1
    err = capsys.readouterr().err
    assert [line for line in err.splitlines() if "b.png" in line] == [
        f"blade predict: {folder / 'b.png'}: unexpected LinAlgError: singular matrix (a bug; please "
        f"report it with this photo)"]
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["done"] == ["a", "c"]


def test_an_output_folder_that_cannot_be_written_is_one_line(tmp_path, monkeypatch):
    folder = tmp_path / "photos"
    folder.mkdir()
    Image.fromarray(np.zeros((8, 8, 3), np.uint8)).save(folder / "a.png")

    def full_disk(*args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(predict_run, "write_prediction", full_disk)
    from bedlamcc.errors import OutputError
    with pytest.raises(OutputError, match=r"cannot write the files of .*a.png into .*out \(No space left on device\)"):
        predict_run.predict_photos([str(folder)], tmp_path / "out", predictor=StandIn())


def test_a_set_up_error_stops_the_batch_with_its_own_line(tmp_path):
    from bedlamcc.errors import ConfigError

    folder = tmp_path / "photos"
    folder.mkdir()
    Image.fromarray(np.zeros((8, 8, 3), np.uint8)).save(folder / "a.png")

    class NoMediaPipe(StandIn):
        def predict(self, photo, mask=None):
            raise ConfigError("person masks need MediaPipe: pip install 'bedlamcc[wild]' (or give --mask)")

    with pytest.raises(ConfigError, match="need MediaPipe"):
        predict_run.predict_photos([str(folder)], tmp_path / "out", predictor=NoMediaPipe())
