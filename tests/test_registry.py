"""The method registry: registering, entry-point discovery, and the duplicate-name error."""

from __future__ import annotations

import sys
from importlib import metadata
from pathlib import Path

import pytest

from skyscan.errors import RegistryError
from skyscan.registry import ENTRY_POINT_GROUP, Registry


class Dummy:
    def __init__(self, radius_m: float = 1.0):
        self.radius_m = radius_m


def test_register_and_create():
    reg = Registry()
    reg.register("dummy", Dummy)
    reg._loaded = True  # no entry points in this test
    assert reg.names() == ["dummy"]
    assert reg.create("dummy", radius_m=2.5).radius_m == 2.5
    reg.register("dummy", Dummy)  # the same factory again is harmless
    with pytest.raises(RegistryError, match="unknown method 'other'; registered: dummy"):
        reg.get("other")


def test_duplicate_name_names_both_sources():
    reg = Registry()
    reg.register("dummy", Dummy, source="skyscan.methods.builtin")
    with pytest.raises(RegistryError) as e:
        reg.register("dummy", lambda: None, source="entry point 'dummy = pkg:f' in pkg 1.0")
    assert "'dummy' is registered twice" in str(e.value)
    assert "skyscan.methods.builtin" in str(e.value) and "pkg 1.0" in str(e.value)


def _write_plugin(site: Path, dist: str, module: str, names: list[str]) -> None:
    (site / f"{module}.py").write_text(
        "class Method:\n    def __init__(self, k=1):\n        self.k = k\n")
    info = site / f"{dist}-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 1.0\n")
    eps = "\n".join(f"{n} = {module}:Method" for n in names)
    (info / "entry_points.txt").write_text(f"[{ENTRY_POINT_GROUP}]\n{eps}\n")


def test_entry_point_discovery_from_an_installed_distribution(tmp_path: Path, monkeypatch):
    _write_plugin(tmp_path, "skyscan_test_plugin", "skyscan_test_plugin_mod", ["test-plugin"])
    monkeypatch.syspath_prepend(str(tmp_path))
    reg = Registry()
    assert "test-plugin" in reg.names()
    r = reg.get("test-plugin")
    assert "skyscan_test_plugin 1.0" in r.source
    assert reg.create("test-plugin", k=3).k == 3
    sys.modules.pop("skyscan_test_plugin_mod", None)


def test_entry_point_clashing_with_a_registered_name(tmp_path: Path, monkeypatch):
    _write_plugin(tmp_path, "clash_plugin", "clash_plugin_mod", ["dummy"])
    monkeypatch.syspath_prepend(str(tmp_path))
    reg = Registry()
    reg.register("dummy", Dummy, source="tests")
    reg.load_entry_points()  # the clash is kept aside by name, it does not stop the loading
    with pytest.raises(RegistryError, match=r"'dummy' is registered twice: by tests and by entry "
                                            r"point 'dummy = clash_plugin_mod:Method' in clash_plugin 1.0"):
        reg.get("dummy")
    assert "dummy" not in reg.names() and "dummy" in reg.problems()
    sys.modules.pop("clash_plugin_mod", None)


def _write_broken_plugin(site: Path) -> None:
    (site / "broken_plugin_mod.py").write_text("import numpy_that_is_not_installed\n")
    info = site / "broken_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken_plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[{ENTRY_POINT_GROUP}]\naaa-broken = broken_plugin_mod:M\n")


def test_a_broken_plugin_is_reported_by_name_and_hides_no_other(tmp_path: Path, monkeypatch, capsys):
    # "aaa-broken" sorts (and, in most environments, loads) before the good plugin
    _write_broken_plugin(tmp_path)
    _write_plugin(tmp_path, "good_plugin", "good_plugin_mod", ["zzz-good"])
    monkeypatch.syspath_prepend(str(tmp_path))
    reg = Registry()
    assert "zzz-good" in reg.names() and reg.create("zzz-good", k=2).k == 2
    problems = reg.problems()
    assert list(problems) == ["aaa-broken"]
    assert "broken_plugin_mod:M' in broken_plugin 0.1 failed to load: ModuleNotFoundError" in problems["aaa-broken"]
    with pytest.raises(RegistryError, match="'aaa-broken'.*failed to load"):
        reg.get("aaa-broken")
    with pytest.raises(RegistryError, match="unknown method 'other'; registered: .*zzz-good.*; broken: aaa-broken"):
        reg.get("other")

    import skyscan.registry
    from skyscan.bench.cli import main

    monkeypatch.setattr(skyscan.registry, "methods", Registry())
    assert main(["methods"]) == 1
    out, err = capsys.readouterr()
    assert "zzz-good" in out
    assert err.strip().splitlines() == [f"skyscan methods: error: {problems['aaa-broken']}"]
    for mod in ("good_plugin_mod", "broken_plugin_mod"):
        sys.modules.pop(mod, None)


def test_fake_entry_points_are_injectable():
    eps = [metadata.EntryPoint(name="dummy", value="test_registry:Dummy", group=ENTRY_POINT_GROUP)]
    reg = Registry()
    reg.load_entry_points(eps)
    assert reg.get("dummy").factory is Dummy
