"""The package layout: one import package, layers that import only what they may.

The checker's independence is visible in what importing it loads: none of the
engine's search, leg solver, enclosures, paver or scheduling code.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import zipfile

import pytest

from tests.helpers import ROOT

ENGINE_MODULES = ("search", "legs", "paving", "paver", "distribute", "engine", "points")


def loaded_after(statement: str) -> set[str]:
    """The pcr_certify modules a fresh interpreter holds after running ``statement``."""
    code = (f"import sys, json\n{statement}\n"
            "print(json.dumps(sorted(m for m in sys.modules if m.startswith('pcr_certify'))))")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, cwd="/")
    return set(json.loads(out.stdout.splitlines()[-1]))


@pytest.mark.parametrize("checker", ["pcr_certify.regions.verify", "pcr_certify.regions.zonecheck"])
def test_importing_the_checker_loads_no_engine_code(checker):
    # the zone checker's lazy imports (zones' lower bounds, the proof kernel) are loaded too
    loaded = loaded_after(f"import {checker}\nimport pcr_certify.regions.zones, pcr_certify.certify.kernel")
    engine = {m for m in loaded if m.rsplit(".", 1)[-1] in ENGINE_MODULES}
    assert checker in loaded
    assert not engine, f"the checker pulls in engine modules: {sorted(engine)}"


def test_the_isolation_check_can_fail():
    """The same check on the engine's own entry point does see the engine (the test is not vacuous)."""
    loaded = loaded_after("import pcr_certify.certify.engine")
    assert {m for m in loaded if m.rsplit(".", 1)[-1] in ENGINE_MODULES}


def test_the_wheel_installs_one_top_level_import_package(tmp_path):
    """What ``pip install .`` puts into site-packages is what the wheel holds: one package, pcr_certify."""
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(ROOT), "-w", str(tmp_path)],
                   check=True, capture_output=True)
    (wheel,) = tmp_path.glob("*.whl")
    with zipfile.ZipFile(wheel) as z:
        roots = {name.split("/")[0] for name in z.namelist()}
        top_level = [n for n in z.namelist() if n.endswith("top_level.txt")]
        assert not top_level or z.read(top_level[0]).decode().split() == ["pcr_certify"]
    assert {r for r in roots if not r.endswith(".dist-info")} == {"pcr_certify"}, roots
    assert {"pcr_certify/symbolic/_generated.py", "pcr_certify/certify/box.py", "pcr_certify/regions/verify.py",
            "pcr_certify/cli.py"} <= set(zipfile.ZipFile(wheel).namelist())


BARE = re.compile(r"^\s*(from|import)\s+(symbolic|certify|regions|app)(\.|\s|$)", re.M)


def test_no_module_imports_a_folder_as_a_top_level_package():
    """Modules import ``pcr_certify.certify`` (or relative), never ``certify``: that only works in the tree."""
    offenders = []
    for folder in ("app", "symbolic", "certify", "regions", "tests", "bench"):
        for path in (ROOT / folder).glob("*.py"):
            for m in BARE.finditer(path.read_text()):
                offenders.append(f"{path.relative_to(ROOT)}: {m.group(0).strip()}")
    assert not offenders, offenders
