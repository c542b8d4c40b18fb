"""Every bad input: one line on stderr naming what is wrong, a non-zero exit, nothing written.

One table: (case, what the user runs, the fragment the one line must hold). YAML cases override the
``tiny`` preset; dataset cases edit a valid dataset's ``dataset.yaml`` by hand and run both ``info``
and ``validate``.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
from pathlib import Path

import pytest
import yaml

from skyscan.bench.cli import main

from conftest import write_dataset

YAML_CASES = [
    ("drones backwards", "scene: {drones: [3, 1]}", "scene.drones must be a [min, max] range with min <= max, got [3, 1]"),
    ("negative drones", "scene: {drones: [-2, -1]}", "scene.drones (a [min, max] range) must be >= 0 at both ends"),
    ("rotation 0", "sensor: {rotation_hz: 0}", "sensor.rotation_hz must be in [1, 50] Hz (spinning LiDARs"),
    ("rotation slow", "sensor: {rotation_hz: 1e-6}", "sensor.rotation_hz must be in [1, 50] Hz"),
    ("rotation fast", "sensor: {rotation_hz: 400}", "sensor.rotation_hz must be in [1, 50] Hz"),
    ("negative sigma", "sensor: {noise: {range_sigma_m: -0.1}}", "sensor.noise.range_sigma_m must be >= 0, got -0.1"),
    ("negative tree", "scene: {tree_height_m: [-4.0, 12.0]}", "scene.tree_height_m (a [min, max] range) must be > 0"),
    ("inf", "sensor: {rotation_hz: .inf}", "sensor.rotation_hz must be a finite number, got inf"),
    ("nan", "scene: {drone_span_m: [.nan, 1.0]}", "scene.drone_span_m[0] must be a finite number, got nan"),
    ("blob", "scene: {primitive_kinds: [cube, blob]}", "scene.primitive_kinds must be a non-empty list of 'cube'"),
    ("margin", "scene: {margin_m: -5}", "scene.margin_m must be >= 0, got -5"),
    ("clearance", "scene: {sensor_clearance_m: -1}", "scene.sensor_clearance_m must be >= 0, got -1"),
    ("hexacopters", "scene: {hexacopter_fraction: 7}", "scene.hexacopter_fraction must be in [0, 1], got 7"),
    ("leaf size", "scene: {leaf_size_m: 0}", "scene.leaf_size_m must be > 0, got 0"),
    ("ranges", "sensor: {min_range_m: 50, max_range_m: 10}", "sensor.min_range_m (50 m) must be below max_range_m (10 m)"),
    ("min over the model", "sensor: {min_range_m: 150}", "must be below max_range_m (120 m, the hdl64e's own)"),
    ("negative seed", "seed: -3", "seed must be >= 0, got -3"),
    ("group a/b", "groups: [{name: a/b}]", "groups[0].name must be 1-64 letters, digits"),
    ("group in a group", "groups: [{name: x, motion: {drones: [0, 2]}}]", "groups[0].motion.drones (a [min, max] range) must be >= 1"),
    ("group sensor nan", "groups: [{name: x, sensor: .nan}]", "groups[0].sensor must be a mapping, not nan"),
    ("group scene list", "groups: [{name: x, scene: [1, 2]}]", "groups[0].scene must be a mapping, not [1, 2]"),
    ("groups a number", "groups: 5", "groups must be a list of mappings, not 5"),
    ("no room", "scene: {sensor_clearance_m: 40.0}", "scene.sensor_clearance_m (40 m) leaves no room in a 50 m field"),
    ("huge", "groups: [{name: scene, count: 2000000}]", "ask for 2000000 sequences; a dataset holds at most 100000"),
    ("train fraction", "train_fraction: 1.5", "train_fraction must be in [0, 1], got 1.5"),
    ("nothing", "groups: [{name: scene, count: 0}]", "groups ask for no sequences (every count is 0)"),
    ("not yaml", "scene: {drones: [1, 2]", "not valid YAML (while parsing a flow mapping"),
]


def _tree(root: Path) -> dict[str, str]:
    if not root.exists():
        return {}
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def _one_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    return err[0]


@pytest.mark.parametrize("case, text, fragment", YAML_CASES, ids=[c[0] for c in YAML_CASES])
def test_bad_yaml_is_one_line_and_writes_nothing(tmp_path: Path, capsys, case, text, fragment):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("preset: tiny\n" + text + "\n")
    out = tmp_path / "out"
    assert main(["generate", str(cfg), "--out", str(out), "--no-progress"]) == 1
    line = _one_line(capsys)
    assert line.startswith(f"skyscan generate: error: {cfg}: ") and fragment in line, line
    assert not out.exists()


def test_a_config_that_is_not_utf8_is_one_line(tmp_path: Path, capsys):
    cfg = tmp_path / "latin1.yaml"
    cfg.write_bytes("preset: tiny\ndescription: Gelände\n".encode("latin-1"))
    assert main(["generate", str(cfg), "--out", str(tmp_path / "out"), "--no-progress"]) == 1
    line = _one_line(capsys)
    assert line.startswith(f"skyscan generate: error: {cfg}: not valid YAML ('utf-8' codec can't decode"), line


def _unwritable(tmp_path: Path, request) -> Path:
    """A folder this process cannot write into, also as root (which ignores permission bits)."""
    d = tmp_path / "readonly"
    d.mkdir()
    d.chmod(0o555)
    request.addfinalizer(lambda: d.chmod(0o755))
    if not os.access(d, os.W_OK):
        return d
    if subprocess.run(["chattr", "+i", str(d)], capture_output=True).returncode == 0:
        request.addfinalizer(lambda: subprocess.run(["chattr", "-i", str(d)]))
        return d
    return Path("/sys/skyscan-unwritable")  # sysfs refuses mkdir even to root


CLI_CASES = [
    ("seed -1", ["--seed", "-1"], "--seed must be >= 0, got -1"),
    ("workers -1", ["--workers", "-1"], "--workers must be >= 1, got -1 (leave it out for one worker per core)"),
    ("workers 0", ["--workers", "0"], "--workers must be >= 1, got 0"),
    ("out is a file", "FILE", "is a file, not a folder"),
    ("out is read-only", "READONLY", "cannot write the dataset there"),
]


@pytest.mark.parametrize("case, extra, fragment", CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_bad_command_line_is_one_line_and_writes_nothing(tmp_path: Path, capsys, request, case, extra,
                                                         fragment):
    out = tmp_path / "out"
    if extra == "FILE":
        out.write_text("my file")
        extra = []
    elif extra == "READONLY":
        out = _unwritable(tmp_path, request) / "out"
        extra = []
    before = _tree(out.parent)
    assert main(["generate", "tiny", "--out", str(out), "--no-progress", *extra]) == 1
    line = _one_line(capsys)
    assert line.startswith("skyscan generate: error: ") and fragment in line, line
    assert _tree(out.parent) == before


PERF_CASES = [
    (["generate", "--scans", "-5"], "perf generate: --scans must be >= 1, got -5"),
    (["generate", "--repeat", "0"], "perf generate: --repeat must be >= 1, got 0"),
    (["generate", "--subrays", "-3"], "perf generate: --subrays must be >= 0, got -3"),
    (["generate", "--preset", "bogus"], "unknown preset 'bogus'"),
    (["io", "--repeat", "0"], "perf io: --repeat must be >= 1, got 0"),
    (["workers", "--workers", "1"], "--workers must be >= 2, got 1"),
    (["workers", "--repeat", "-1"], "perf workers: --repeat must be >= 1, got -1"),
    (["workers", "--preset", "bogus"], "unknown preset 'bogus'"),
    (["pool", "--workers", "1"], "a pool needs --workers >= 2, got 1"),
    (["pool", "--repeat", "0"], "perf pool: --repeat must be >= 1, got 0"),
    (["pool", "--preset", "bogus"], "unknown preset 'bogus'"),
    (["pool", "--json", "/no/such/folder/pool.json"], "perf pool: --json /no/such/folder/pool.json: no folder /no/such/folder"),
    # an option the benchmark does not read is refused, not silently ignored
    (["segment", "--dataset", "data/x"], "perf segment: --dataset does not apply; it takes --scans, --repeat (and --json)"),
    (["io", "--preset", "hard", "--scans", "3"], "perf io: --scans, --preset do not apply; it takes --dataset, --repeat"),
    (["generate", "--workers", "2"], "perf generate: --workers does not apply"),
    (["memory", "--dataset", "data/x", "--preset", "hard"], "with --dataset nothing is generated"),
    (["memory", "--workers", "0"], "perf memory: --workers must be >= 1, got 0"),
]


@pytest.mark.parametrize("args, fragment", PERF_CASES, ids=[" ".join(c[0]) for c in PERF_CASES])
def test_bad_perf_flags_are_one_line(capsys, args, fragment):
    assert main(["perf", *args]) == 1
    line = _one_line(capsys)
    assert line.startswith("skyscan perf: error: ") and fragment in line, line


#: (command, its flags, the fragment the one line must hold); OUT is what it must not write
VALUE_CASES = [
    (["run", "rbnn-features"], ["--param", "nosuch=1"], "rbnn-features: no parameter 'nosuch'; it takes radius, min_size"),
    (["run", "rbnn-features"], ["--param", "radius=abc"], "radius must be a positive finite number of metres, got 'abc'"),
    (["run", "rbnn-features"], ["--param", "radius=true"], "radius must be a positive finite number of metres, got True"),
    (["run", "rbnn-features"], ["--param", "min_size=2.5"], "min_size must be an integer >= 1, got 2.5"),
    (["run", "rbnn-voxnet"], ["--param", "epochs=0"], "epochs must be an integer >= 1, got 0"),
    (["run", "rbnn-voxnet"], ["--param", "min_steps=-5"], "min_steps must be an integer >= 0, got -5"),
    (["run", "rbnn-voxnet"], ["--param", "lr=-1"], "lr must be a finite number > 0, got -1"),
    (["run", "rbnn-pointnet"], ["--param", "batch_size=0"], "batch_size must be an integer >= 1, got 0"),
    (["run", "rbnn-voxnet-kf"], ["--param", 'detector={"negatives_per_positive": -1}'],
     "negatives_per_positive must be a finite number >= 0"),
    (["run", "rbnn-voxnet-kf"], ["--param", "similarity_threshold=2"], "similarity_threshold must be a number in (0, 1], got 2"),
    (["run", "rbnn-voxnet-corr"], ["--param", "accel_psd=nan"], "accel_psd must be a number in (0, inf), got nan"),
    # 1e-3 is a number (YAML had read it as the string '1e-3'): the error is the next parameter's
    (["run", "rbnn-voxnet"], ["--param", "lr=1e-3", "--param", "epochs=0"], "epochs must be an integer >= 1, got 0"),
    (["run", "rbnn-features"], ["--param", "min_size=[1,"], "--param 'min_size=[1,': '[1,' is not a valid list or mapping"),
    (["run", "rbnn-features"], ["--param", "=3"], "--param '=3': expected KEY=VALUE"),
    (["run", "rbnn-features"], ["--sequences", "linear-00000", "nosuch"], "no test sequence 'nosuch' in the manifest"),
    (["run", "rbnn-features"], ["--sequences", "linear-00000", "linear-00000"],
     "test sequence 'linear-00000' given twice"),
    (["protocol", "segmentation"], ["--radii", "0.5,abc"], "--radii '0.5,abc': 'abc' is not a radius in m"),
    (["protocol", "segmentation"], ["--radii", "0.5,-1"], "--radii '0.5,-1': '-1' must be > 0"),
    (["protocol", "segmentation"], ["--min-sizes", "3,2.5"], "--min-sizes '3,2.5': '2.5' is not a whole number of points"),
]


@pytest.mark.parametrize("command, args, fragment", VALUE_CASES,
                         ids=[" ".join(c[0][:1] + c[1]) for c in VALUE_CASES])
def test_bad_method_and_sweep_values_are_one_line_and_write_nothing(tiny_dataset, tmp_path, capsys, command,
                                                                     args, fragment):
    out = tmp_path / "out"  # a run folder, or the sweep's JSON
    assert main([*command, "--dataset", str(tiny_dataset), "--out", str(out), *args]) == 1
    line = _one_line(capsys)
    assert line.startswith(f"skyscan {command[0]}: error: ") and fragment in line, line
    assert not (out / "run.yaml").exists() and not out.is_file()


def test_a_bad_value_under_overwrite_keeps_the_finished_run(tiny_dataset, tmp_path, capsys):
    """``--overwrite`` replaces a finished run only once the new one is built and fitted."""
    out = tmp_path / "run"
    assert main(["run", "grid-gauss", "--dataset", str(tiny_dataset), "--out", str(out)]) == 0
    before = _tree(out)
    for bad in (["--param", "nosuch=1"], ["--param", "cell_m=-1"]):
        capsys.readouterr()
        assert main(["run", "grid-gauss", "--dataset", str(tiny_dataset), "--out", str(out), "--overwrite",
                     *bad]) == 1
        _one_line(capsys)
        assert _tree(out) == before, bad


MANIFEST_CASES = [
    ("seed abc", lambda d: d.update(seed="abc"), "dataset.yaml: seed must be an integer, got str 'abc'"),
    ("frames many", lambda d: d["sequences"][0].update(frames="many"),
     "dataset.yaml: sequences[0].frames must be an integer, got str 'many'"),
    ("splits list", lambda d: d.update(splits=["seq000"]), "dataset.yaml: splits must be a mapping, got list"),
    ("splits int", lambda d: d.update(splits=3), "dataset.yaml: splits must be a mapping, got int 3"),
    ("split members int", lambda d: d.update(splits={"train": 3}), "dataset.yaml: splits.train must be a list"),
    ("sequences a mapping", lambda d: d.update(sequences={"a": 1}), "dataset.yaml: sequences must be a list"),
    ("negative points", lambda d: d["sequences"][1].update(points=-1), "sequences[1].points must be >= 0"),
    ("file outside", lambda d: d["sequences"][1].update(file="../../etc/passwd"),
     "sequences[1].file '../../etc/passwd' must be a relative path inside sequences/"),
    ("bad sha", lambda d: d["sequences"][0].update(sha256="xyz"), "sequences[0].sha256 must be 64 lowercase hex"),
    ("duplicate file", lambda d: d["sequences"][1].update(file="seq000.mcap"), "sequence file 'seq000.mcap' is listed twice"),
]


@pytest.mark.parametrize("command", ["info", "validate"])
@pytest.mark.parametrize("case, edit, fragment", MANIFEST_CASES, ids=[c[0] for c in MANIFEST_CASES])
def test_hand_edited_manifest_is_one_line_under_info_and_validate(tmp_path: Path, capsys, command, case,
                                                                  edit, fragment):
    root = write_dataset(tmp_path / "ds", n_frames=1, n_points=10)
    path = root / "dataset.yaml"
    doc = yaml.safe_load(path.read_text())
    edit(doc)
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    before = _tree(root)
    assert main([command, str(root)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert "Traceback" not in "\n".join(err)
    problems = [ln for ln in err if not ln.endswith("problem(s))")]  # validate adds a summary line
    assert len(problems) == 1 and fragment in problems[0], err
    assert _tree(root) == before


def _ros2_bag(root: Path) -> Path:
    root.mkdir()
    (root / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  version: 8\n"
                                        "  storage_identifier: mcap\n")
    (root / "bag_0.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\0" * 64 + b"\x89MCAP0\r\n")
    return root


def _kitti(root: Path) -> Path:
    (root / "sequences" / "00" / "velodyne").mkdir(parents=True)
    (root / "sequences" / "00" / "velodyne" / "000000.bin").write_bytes(b"\0" * 16)
    return root


@pytest.mark.parametrize("command", ["info", "validate"])
@pytest.mark.parametrize("make, kind", [(_ros2_bag, "a ROS 2 bag"), (_kitti, "SemanticKITTI"),
                                        (lambda r: r.mkdir() or r, None)])
def test_a_folder_that_is_not_a_dataset_says_what_it_is_not(tmp_path: Path, capsys, command, make, kind):
    root = make(tmp_path / "folder")
    before = _tree(root)
    assert main([command, str(root)]) == 1
    err = capsys.readouterr().err
    assert f"{root}: not a skyscan dataset (no dataset.yaml" in err
    assert (kind or "no dataset.yaml)") in err
    assert "--resume" not in err and _tree(root) == before


def test_an_interrupted_run_keeps_its_resume_advice(tmp_path: Path, capsys):
    from skyscan.format import DatasetWriter

    DatasetWriter(tmp_path / "ds", "0" * 64)
    assert main(["info", str(tmp_path / "ds")]) == 1
    line = _one_line(capsys)
    assert "is an interrupted skyscan run" in line and "--resume" in line


@pytest.mark.parametrize("text, fragment", [
    ("scene: {field_size_m: 12.0, sensor_clearance_m: 7.5, trees: [1, 1], primitives: [0, 0], drones: [0, 0]}",
     "every draw came within scene.sensor_clearance_m (7.5 m) of the sensor"),
    ("scene: {field_size_m: 12.0, trees: [40, 40], max_tries: 30}",  # the first tree is 5.6 m wide
     "every draw came within scene.sensor_clearance_m (3 m) of the sensor"),
    ("scene: {field_size_m: 20.0, sensor_clearance_m: 1.0, trees: [40, 40], canopy_radius_m: [1.0, 1.2], "
     "primitives: [0, 0], drones: [0, 0], max_tries: 30}",
     "draws came within scene.margin_m (0.5 m) of the"),
])
def test_an_impossible_layout_names_its_real_cause(tmp_path: Path, capsys, text, fragment):
    cfg = tmp_path / "crowded.yaml"
    cfg.write_text(f"preset: tiny\n{text}\ngroups:\n  - {{name: scene, scenario: static, count: 1}}\n")
    out = tmp_path / "out"
    assert main(["generate", str(cfg), "--out", str(out), "--workers", "1", "--no-progress"]) == 1
    line = _one_line(capsys)
    assert "sequence scene-00000: cannot place object" in line and fragment in line, line
    assert not (out / "dataset.yaml").exists()  # nothing that looks complete


def test_lazily_spawned_sequence_seeds_are_the_spawned_ones():
    """Planning spawns each sequence's seed on demand; it must be numpy's own spawn, in order."""
    import numpy as np

    from skyscan.generators.dataset import sequence_seed
    from skyscan.generators.presets import resolve

    cfg, _ = resolve("tiny", seed=11)
    spawned = np.random.SeedSequence(11).spawn(6)
    for i, want in enumerate(spawned):
        assert sequence_seed(cfg, i).generate_state(4).tolist() == want.generate_state(4).tolist()


def test_a_large_dataset_starts_writing_before_it_is_planned_whole(tmp_path, monkeypatch):
    """100 000 sequences: the first is written after planning one job, not all of them."""
    from skyscan.generators import dataset as gd
    from skyscan.generators.presets import resolve

    cfg_path = tmp_path / "big.yaml"
    cfg_path.write_text("preset: tiny\ngroups:\n  - {name: scene, scenario: static, count: 100000}\n")
    cfg, preset = resolve(cfg_path)
    planned = []
    real_plan = gd.iter_plan

    def counting_plan(c):
        for item in real_plan(c):
            planned.append(item[0])
            yield item

    class FirstJob(Exception):
        pass

    def first_job(job):
        raise FirstJob(job.sequence_id)

    monkeypatch.setattr(gd, "iter_plan", counting_plan)
    monkeypatch.setattr(gd, "write_job", first_job)
    with pytest.raises(FirstJob, match="scene-00000"):
        gd.generate_dataset(cfg, tmp_path / "out", preset=preset, workers=1)
    assert planned == ["scene-00000"]


#: (argv with DATA for the dataset, the fragment of the one error line)
RANGE_CASES = [
    (["protocol", "paper", "--dataset", "DATA", "--out", "OUT", "--shuffles", "0"], "--shuffles must be >= 1, got 0"),
    (["protocol", "held-out", "--dataset", "DATA", "--out", "OUT", "--repeats", "0"], "--repeats must be >= 1, got 0"),
    (["protocol", "paper", "--dataset", "DATA", "--out", "OUT", "--bootstrap", "-1"], "--bootstrap must be >= 0, got -1"),
    (["protocol", "ablation", "--dataset", "DATA", "--out", "OUT", "--seed", "-2"], "--seed must be >= 0, got -2"),
    (["track", "DATA", "--detector", "OUT", "--threshold-m", "nan"], "--threshold-m must be a finite number > 0, got nan"),
    (["track", "DATA", "--detector", "OUT", "--min-points", "-1"], "--min-points must be >= 0, got -1"),
    (["track", "DATA", "--detector", "OUT", "--seed", "-1"], "--seed must be >= 0, got -1"),
    (["run", "rbnn-features", "--dataset", "DATA", "--out", "OUT", "--seed", "-5"], "--seed must be >= 0, got -5"),
    (["info", "DATA", "--min-points", "-3"], "--min-points must be >= 0, got -3"),
]


@pytest.mark.parametrize("argv, fragment", RANGE_CASES, ids=[" ".join(c[0][:2] + c[0][-2:]) for c in RANGE_CASES])
def test_numbers_out_of_range_are_one_line_before_any_work(tiny_dataset, tmp_path, capsys, argv, fragment):
    out = tmp_path / "out"
    argv = [str(tiny_dataset) if a == "DATA" else str(out) if a == "OUT" else a for a in argv]
    assert main(argv) == 1
    line = _one_line(capsys)
    assert line.startswith(f"skyscan {argv[0]}: error: ") and fragment in line, line
    assert not out.exists()


@pytest.mark.parametrize("where", ["folder", "under a file"])
@pytest.mark.parametrize("argv, option", [
    (["protocol", "segmentation", "--dataset", "DS", "--out", "OUT"], "--out"),
    (["protocol", "paper", "--dataset", "DS", "--out", "OUT"], "--out"),
    (["track", "DS", "--detector", "CKPT", "--json", "OUT"], "--json"),
    (["perf", "io", "--dataset", "DS", "--json", "OUT"], "perf io: --json"),
])
def test_an_output_file_that_cannot_be_written_is_refused_before_the_work(dataset, tmp_path, capsys,
                                                                          monkeypatch, argv, option, where):
    """Found by a sweep of output arguments: a --out or --json naming a folder, or a path under a
    file, failed only when the result was written, after the whole protocol had run."""
    import skyscan.bench.perf as perf
    import skyscan.bench.protocol_cli as pc
    import skyscan.bench.track_protocol as tp

    def no_work(*a, **k):
        raise AssertionError("the work started")

    for mod, name in ((pc, "run_sweep"), (pc, "run"), (tp, "run_protocol"), (perf, "perf_io")):
        if hasattr(mod, name):
            monkeypatch.setattr(mod, name, no_work)
    (tmp_path / "afile").write_text("x")
    (tmp_path / "adir").mkdir()
    ckpt = tmp_path / "d.pt"
    ckpt.write_bytes(b"")
    out = tmp_path / "adir" if where == "folder" else tmp_path / "afile" / "r.json"
    subs = {"DS": str(dataset), "OUT": str(out), "CKPT": str(ckpt)}
    assert main([subs.get(a, a) for a in argv]) == 1
    line = _one_line(capsys)
    want = "is a folder; give the file to write" if where == "folder" else f"{tmp_path / 'afile'} is a file, not a folder"
    assert f"{option} {out}: {want}" in line, line
