"""Artifacts prove they are whole: a truncated or edited file found by its key is recomputed, never used."""

import json

import pytest

from vantage import protocols
from vantage.data.render import render_dataset
from vantage.fileio import digest_path, read_sealed_json, verified, write_sealed_json
from vantage.training import checkpoint_intact, train
from vantage.viewpoints import Viewpoint

TINY = {"batch_size": 8, "feature_dim": 16, "keypoints": 8, "actor_layers": (32, 32), "steps": 2, "crop": None}


def truncate(path, keep: float = 0.5) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])


def flip_last_byte(path) -> None:
    data = bytearray(path.read_bytes())
    data[-1] ^= 0xFF
    path.write_bytes(bytes(data))


def test_a_sealed_record_detects_edits_and_truncation(tmp_path, capsys) -> None:
    path = tmp_path / "eval.json"
    write_sealed_json(path, {"successes": 3, "trials": 4})
    assert read_sealed_json(path) == {"successes": 3, "trials": 4}
    path.write_text(path.read_text().replace('"successes": 3', '"successes": 4'))
    assert read_sealed_json(path) is None
    assert "does not match the digest" in capsys.readouterr().err
    write_sealed_json(path, {"successes": 3, "trials": 4})
    truncate(path)
    assert read_sealed_json(path) is None and "not readable JSON" in capsys.readouterr().err
    path.write_text(json.dumps({"successes": 1, "trials": 2}))  # written before records carried a digest
    assert read_sealed_json(path) == {"successes": 1, "trials": 2}
    assert read_sealed_json(tmp_path / "missing.json") is None


def test_a_sealed_file_is_verified_and_an_unsealed_one_sealed_once_readable(tmp_path) -> None:
    path = tmp_path / "a.bin"
    path.write_bytes(b"whole")
    assert not verified(path)  # no digest and no way to read it: not trusted
    assert verified(path, unsealed_ok=lambda p: p.read_bytes() == b"whole") and digest_path(path).exists()
    assert verified(path)
    path.write_bytes(b"whale")
    assert not verified(path)
    assert not verified(tmp_path / "none.bin")


def test_a_damaged_render_is_rendered_again(lift_raw, tmp_path) -> None:
    out = tmp_path / "view.hdf5"
    first = render_dataset(lift_raw, Viewpoint(30, 0), out, size=16, progress=False)
    assert not first.reused and digest_path(out).exists()
    whole = out.read_bytes()
    assert render_dataset(lift_raw, Viewpoint(30, 0), out, size=16, progress=False).reused
    for damage in (truncate, flip_last_byte):
        damage(out)
        again = render_dataset(lift_raw, Viewpoint(30, 0), out, size=16, progress=False)
        assert not again.reused and out.read_bytes() == whole  # rendering is deterministic: the same file again
    digest_path(out).unlink()  # a file rendered before digests existed: reused when its key reads, and sealed
    assert render_dataset(lift_raw, Viewpoint(30, 0), out, size=16, progress=False).reused
    assert digest_path(out).exists()


@pytest.mark.parametrize("damage", [truncate, flip_last_byte])
def test_a_damaged_checkpoint_is_trained_again(lift_default, tmp_path, damage) -> None:
    out = tmp_path / "pi0"
    first = train("bc", "cpu", [lift_default], out, overrides=TINY, progress=False)
    assert checkpoint_intact(out)
    whole = (out / "model.safetensors").read_bytes()
    damage(out / "model.safetensors")
    assert not checkpoint_intact(out)
    again = train("bc", "cpu", [lift_default], out, overrides=TINY, progress=False)
    assert not again.reused and again.key == first.key and checkpoint_intact(out)
    assert again.meta["weights_sha256"] == first.meta["weights_sha256"]  # seeded: the same weights again
    assert (out / "model.safetensors").stat().st_size == len(whole)
    damage(out / "optimizer.pt")
    assert not checkpoint_intact(out)


def test_a_checkpoint_from_before_file_digests_is_checked_by_its_tensors(lift_default, tmp_path) -> None:
    out = tmp_path / "pi0"
    train("bc", "cpu", [lift_default], out, overrides=TINY, progress=False)
    meta = json.loads((out / "policy.json").read_text())
    for key in ("weights_file_sha256", "optimizer_sha256"):
        del meta[key]
    (out / "policy.json").write_text(json.dumps(meta))
    assert checkpoint_intact(out)
    truncate(out / "model.safetensors", keep=0.9)
    assert not checkpoint_intact(out)


def test_protocol_versions_change_keys_only_past_version_1(monkeypatch) -> None:
    assert protocols.key_parts("policy") == [] and protocols.stale({"evaluation": 2, "checkpoint": 2}) == {}
    monkeypatch.setitem(protocols.PROTOCOLS, "policy", (2, "a changed protocol"))
    assert protocols.key_parts("policy") == ["policy protocol 2"]
    assert protocols.stale({"evaluation": 2, "checkpoint": 2}) == {"policy": (1, 2)}
    assert protocols.stale(protocols.current()) == {}


def test_per_view_scenes_are_evaluation_protocol_2_and_shared_ones_keep_version_1s_keys(monkeypatch) -> None:
    assert protocols.evaluation_key_parts("per_view") == ["evaluation protocol 2"]
    assert protocols.evaluation_key_parts("shared") == []  # evaluations made before per-view scenes are found
    assert protocols.stale(None) == {"evaluation": (1, 2), "checkpoint": (1, 2)}  # from before: refused on resume
    monkeypatch.setitem(protocols.PROTOCOLS, "evaluation", (3, "a later change"))
    assert protocols.evaluation_key_parts("per_view") == ["evaluation protocol 3"]
