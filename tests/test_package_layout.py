"""The ament_python layout of pg_sim_ros: package manifest, install locations, a middleware-free physics core,
and a real colcon build whose executable is found the way ``ros2 run pg_sim_ros pgsim`` finds it.

ros2cli is not on PyPI, so ``ros2 run`` is reproduced by its two steps: ``get_package_prefix`` from the ament
index (``AMENT_PREFIX_PATH``), then executing ``<prefix>/lib/<package>/<executable>``.
"""

from __future__ import annotations

import ast
import configparser
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from pg_sim_ros.resources import loopback_dds_environment

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "pg_sim_ros"
#: What the package installs and imports, copied into a colcon workspace.
PACKAGE_SOURCES = ("package.xml", "setup.py", "setup.cfg", "resource", "pg_sim_ros", "pg_analysis", "config",
                   "launch")
#: Modules that must import without any ROS middleware.
CORE_MODULES = ("pg_sim_ros.config", "pg_sim_ros.errors", "pg_sim_ros.params_files",
                "pg_sim_ros.gears.geometry", "pg_sim_ros.gears.tooth", "pg_sim_ros.gears.contact",
                "pg_sim_ros.gears.fractal", "pg_sim_ros.gears.pitting", "pg_sim_ros.gears.pieces",
                "pg_sim_ros.gears.stiffness",
                "pg_sim_ros.dynamics.bodies", "pg_sim_ros.dynamics.matrices", "pg_sim_ros.dynamics.modal",
                "pg_sim_ros.dynamics.model",
                "pg_sim_ros.simulation.integrator", "pg_sim_ros.simulation.chunk", "pg_sim_ros.simulation.solver_setup",
                "pg_sim_ros.simulation.schedules", "pg_sim_ros.simulation.solver", "pg_sim_ros.simulation.sensors",
                "pg_sim_ros.simulation.resampler",
                "pg_sim_ros.simulation.profiles", "pg_sim_ros.simulation.ground_truth",
                "pg_sim_ros.io.bags", "pg_sim_ros.io.recording", "pg_sim_ros.io.repair", "pg_sim_ros.io.rig_import",
                "pg_sim_ros.io.streams", "pg_sim_ros.io.contract", "pg_sim_ros.io.writer_lock", "pg_sim_ros.resources",
                "pg_sim_ros.nodes.intake", "pg_sim_ros.nodes.recorder_streams",
                "pg_sim_ros.apps.cli", "pg_sim_ros.apps.commands", "pg_sim_ros.apps.analyze",
                "pg_sim_ros.apps.simulate", "pg_sim_ros.apps.sweep.spec", "pg_sim_ros.apps.sweep.case",
                "pg_sim_ros.apps.sweep.runner", "pg_sim_ros.apps.paper",
                "pg_analysis.kinematics", "pg_analysis.spectra", "pg_analysis.lines", "pg_analysis.features",
                "pg_analysis.envelope", "pg_analysis.order", "pg_analysis.readers", "pg_analysis.monitor",
                "pg_analysis.offline", "pg_analysis.compare")
#: ROS Python packages kept out of the physics core.
ROS_MODULES = ("rclpy", "std_msgs", "sensor_msgs", "diagnostic_msgs")
COLCON_TIMEOUT_S = 300.0
#: The packages whose module graph must have no circle.
OUR_PACKAGES = ("pg_sim_ros", "pg_analysis")
#: Longest module (lines); a longer one is split by job.
MAX_MODULE_LINES = 600


def _env(**extra: str) -> dict[str, str]:
    """Subprocess environment: a copy of ours (the ROS wheels' bootstrap needs it, ROS_NOTES.md), DDS kept on
    this machine (the package's loopback-only Fast DDS profile)."""
    env = dict(loopback_dds_environment(dict(os.environ)))
    env.update(extra)
    return env


def _run(args: list[str], *, cwd: Path, env: dict[str, str], timeout: float = 60.0
         ) -> subprocess.CompletedProcess[str]:
    return subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout, check=False)


def _report(result: subprocess.CompletedProcess[str]) -> str:
    args = [str(arg) for arg in result.args]
    command = " ".join(arg if len(arg) <= 100 else arg[:60].replace("\n", " ") + " ..." for arg in args)
    return (f"command {command} exited {result.returncode}\n"
            f"--- stdout\n{result.stdout[-6000:]}\n--- stderr\n{result.stderr[-6000:]}")


# --- manifest and install locations -----------------------------------------------------------------------

def test_package_xml_is_format_3_ament_python_with_run_dependencies() -> None:
    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.tag == "package"
    assert root.get("format") == "3"
    assert root.findtext("name") == PACKAGE
    assert root.findtext("export/build_type") == "ament_python"
    exec_depends = {element.text for element in root.findall("exec_depend")}
    required = {"rclpy", "rcl_interfaces", "std_msgs", "sensor_msgs", "diagnostic_msgs", "launch", "launch_ros",
                "python3-numpy", "python3-scipy"}
    assert required <= exec_depends, f"missing exec_depend: {sorted(required - exec_depends)}"


def test_setup_cfg_installs_executables_where_ros2_run_looks() -> None:
    parser = configparser.ConfigParser(interpolation=None)
    assert parser.read(ROOT / "setup.cfg"), "setup.cfg not found"
    assert parser.get("develop", "script_dir", fallback=None) == f"$base/lib/{PACKAGE}"
    assert parser.get("install", "install_scripts", fallback=None) == f"$base/lib/{PACKAGE}"
    assert (ROOT / "resource" / PACKAGE).is_file(), "ament index marker resource/pg_sim_ros is missing"


# --- physics core free of middleware ---------------------------------------------------------------------

def test_physics_core_imports_without_rclpy() -> None:
    code = textwrap.dedent(f"""
        import importlib, sys

        BLOCKED = {ROS_MODULES!r}

        class BlockROS:
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in BLOCKED:
                    raise ImportError(f"{{name}} is blocked: the physics core must not import ROS")
                return None

        sys.meta_path.insert(0, BlockROS())
        try:
            import rclpy
        except ImportError:
            pass
        else:
            sys.exit("the rclpy blocker does not work")
        for module in {CORE_MODULES!r}:
            importlib.import_module(module)
        loaded = sorted(m for m in sys.modules if m.split(".")[0] in BLOCKED)
        if loaded:
            sys.exit(f"ROS modules loaded: {{loaded}}")
        print("ok", len({CORE_MODULES!r}))
    """)
    result = _run([sys.executable, "-c", code], cwd=ROOT, env=_env(PYTHONPATH=str(ROOT)))
    assert result.returncode == 0, _report(result)
    assert result.stdout.split() == ["ok", str(len(CORE_MODULES))], _report(result)


def test_the_command_line_parser_loads_no_analysis_stack() -> None:
    """``pgsim --help`` and a bad argument answer without importing the analysis stack, the bag writer or ROS (the
    rig importer's scipy.signal pulled in by the size limits once cost 24 s of a 25-s ``pgsim --help`` on a busy
    machine)."""
    heavy = ("scipy.signal", "scipy.stats", "rosbags", "rclpy", "pg_sim_ros.io.rig_import.importer", "pg_analysis.speed")
    code = textwrap.dedent(f"""
        import sys
        from pg_sim_ros.apps.cli import build_parser
        build_parser()
        print(sorted(m for m in {heavy!r} if m in sys.modules))
    """)
    result = _run([sys.executable, "-c", code], cwd=ROOT, env=_env(PYTHONPATH=str(ROOT)))
    assert result.returncode == 0, _report(result)
    assert result.stdout.strip() == "[]", _report(result)


def test_the_configuration_schema_loads_without_scipy() -> None:
    """``pgsim --help`` and every command's argument check read the schema (:mod:`pg_sim_ros.config`), which imports
    the fault rules; their root finders import ``scipy.optimize`` only when a model is built (it cost 2.5 s of a
    4.7-s ``pgsim --help`` on a busy machine)."""
    code = "import sys; import pg_sim_ros.config; print(sorted(m for m in sys.modules if m.split('.')[0] == 'scipy'))"
    result = _run([sys.executable, "-c", code], cwd=ROOT, env=_env(PYTHONPATH=str(ROOT)))
    assert result.returncode == 0, _report(result)
    assert result.stdout.strip() == "[]", _report(result)


# --- module graph: no import circle, no oversized module ---------------------------------------------------

def _modules() -> dict[str, Path]:
    """Every module of our packages by dotted name (a package by its ``__init__.py``)."""
    found = {}
    for package in OUR_PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return found


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The modules of ``modules`` that module ``name`` imports anywhere in its file (at the top, in functions or
    under ``TYPE_CHECKING``): ``from X import y`` counts as an import of ``X.y`` when that is a module, else of
    ``X``."""
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package[:len(package) - node.level + 1] + ([node.module] if node.module else []))
            targets = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base for alias in node.names]
        else:
            continue
        for target in targets:
            while target and target not in modules:  # import a.b.c of a module a.b: the module
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle of ``graph`` (module -> modules it imports) as ``[a, b, ..., a]``, or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for target in sorted(graph[node]):
            if state.get(target) == 1:
                return path[path.index(target):] + [target]
            if target not in state and (found := visit(target)):
                return found
        state[node] = 2
        path.pop()
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_no_import_circle_among_our_modules() -> None:
    """The folders follow the data, so no module may import, directly or through others, one that imports it."""
    modules = _modules()
    graph = {name: _imports(name, path, modules) for name, path in modules.items()}
    # the graph sees relative, absolute and package imports (`from . import integrator` is the module)
    assert graph["pg_sim_ros.simulation.solver"] >= {"pg_sim_ros.simulation.engine", "pg_sim_ros.config"}
    assert graph["pg_sim_ros.simulation.engine"] >= {"pg_sim_ros.simulation.integrator"}
    assert "pg_sim_ros.io.bags" in graph["pg_analysis.readers"]
    circle = _cycle(graph)
    assert circle is None, "import circle: " + " -> ".join(circle or [])


def test_no_module_over_600_lines() -> None:
    lengths = {name: len(path.read_text(encoding="utf-8").splitlines()) for name, path in _modules().items()}
    long = {name: lines for name, lines in lengths.items() if lines > MAX_MODULE_LINES}
    assert not long, f"modules over {MAX_MODULE_LINES} lines (split them by job): {long}"



def test_the_repository_tracks_no_environment_and_no_link_out_of_it() -> None:
    """A fresh clone holds sources only: no virtual environment, build output or cache, and no symbolic link
    (git stores one as its target path, which on another machine points nowhere or at someone else's files)."""
    if not (ROOT / ".git").exists() or shutil.which("git") is None:
        pytest.skip("not a git checkout")
    listed = subprocess.run(["git", "ls-files", "-s"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    entries = [line.split(maxsplit=3) for line in listed.splitlines()]
    links = [path for mode, _, _, path in entries if mode == "120000"]
    assert not links, f"symbolic links tracked (remove them with git rm --cached): {links}"
    generated = (".venv", "venv", "build", "install", "log", "__pycache__", ".pytest_cache")
    tracked = [path for *_, path in entries if set(Path(path).parts) & set(generated)]
    assert not tracked, f"generated files tracked: {tracked[:10]}"

# --- colcon build and the ros2 run lookup -----------------------------------------------------------------

def _colcon() -> Path:
    """colcon of the venv running the tests (pip package colcon-common-extensions)."""
    colcon = Path(sys.executable).parent / "colcon"
    if not colcon.is_file():
        pytest.fail(f"colcon not found at {colcon}: install the test requirements "
                    "(bash scripts/setup_venv.sh --test)")
    return colcon


def _python_path(prefix: Path) -> list[str]:
    """The directories to put on PYTHONPATH for the package installed under ``prefix`` (what the
    pythonpath hook of ``install/setup.bash`` adds): its site-packages, plus the targets of any egg-link
    (a develop / symlink install)."""
    found: list[str] = []
    sites = sorted(prefix.glob("lib*/python3*/*-packages")) + sorted(prefix.glob("local/lib*/python3*/*-packages"))
    for site in sites:
        if (site / PACKAGE / "__init__.py").is_file():
            found.append(str(site))
        for link in site.glob("*.egg-link"):
            found += [str(site), link.read_text().splitlines()[0].strip()]
    assert found, f"no site-packages with {PACKAGE} under {prefix}: " + \
        ", ".join(str(p.relative_to(prefix)) for p in prefix.rglob("*") if p.is_dir())
    return list(dict.fromkeys(found))


def test_colcon_build_and_ros2_run_lookup(tmp_path: Path) -> None:
    """colcon builds the package; ``ros2 run pg_sim_ros pgsim info --json`` (reproduced) works from it."""
    colcon = _colcon()
    source = tmp_path / "ws" / "src" / PACKAGE
    source.mkdir(parents=True)
    for name in PACKAGE_SOURCES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, source / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        elif path.is_file():
            shutil.copy2(path, source / name)
        else:
            assert name == "config", f"{name} is missing from the repository"
    ws = tmp_path / "ws"
    build = _run([str(colcon), "build", "--base-paths", "src", "--build-base", "build",
                  "--install-base", "install"],
                 cwd=ws, timeout=COLCON_TIMEOUT_S,
                 env=_env(COLCON_HOME=str(tmp_path / "colcon_home"), COLCON_LOG_PATH=str(ws / "log")))
    assert build.returncode == 0, _report(build)

    prefix = ws / "install" / PACKAGE
    executable = prefix / "lib" / PACKAGE / "pgsim"
    assert executable.is_file(), f"{executable} not installed\n{_report(build)}"
    assert os.access(executable, os.X_OK), f"{executable} is not executable"
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / PACKAGE).is_file()
    assert (prefix / "share" / PACKAGE / "package.xml").is_file()
    for preset in ("paper", "paper-healthy", "paper-hertz"):     # params files for --params-file
        assert (prefix / "share" / PACKAGE / "config" / f"{preset}.yaml").is_file()
    assert (prefix / "share" / PACKAGE / "launch" / "pg_sim_stack.launch.py").is_file()   # ros2 launch pg_sim_ros
    assert (prefix / "share" / PACKAGE / "fastdds_loopback.xml").is_file()                # the DDS profile

    env = _env(AMENT_PREFIX_PATH=str(prefix), PYTHONPATH=os.pathsep.join(_python_path(prefix)))
    lookup = _run([sys.executable, "-c", textwrap.dedent(f"""
        import os
        try:
            from ament_index_python.packages import get_package_prefix
        except ImportError:  # the ament index lookup itself: the marker file under each prefix
            def get_package_prefix(name):
                for entry in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
                    if entry and os.path.isfile(os.path.join(
                            entry, "share", "ament_index", "resource_index", "packages", name)):
                        return entry
                raise LookupError(name)
        prefix = get_package_prefix({PACKAGE!r})
        print(os.path.join(prefix, "lib", {PACKAGE!r}, "pgsim"))
        import pg_sim_ros
        print(pg_sim_ros.__file__)
    """)], cwd=tmp_path, env=env)
    assert lookup.returncode == 0, _report(lookup)
    found_executable, module_file = lookup.stdout.split()
    assert Path(found_executable) == executable
    assert Path(module_file).is_relative_to(prefix), f"pg_sim_ros imported from {module_file}, not the build"

    run = _run([found_executable, "info", "--json"], cwd=tmp_path, env=env)
    assert run.returncode == 0, _report(run)
    info = json.loads(run.stdout)
    assert info["derived"]["frequencies"]["mesh_hz"] == 192.0

    # `ros2 run pg_sim_ros simulator`: the node starts from the install, streams, and exits 0 on SIGINT
    simulator = Path(found_executable).with_name("simulator")
    assert simulator.is_file() and os.access(simulator, os.X_OK), f"{simulator} not installed"
    node = subprocess.Popen([str(simulator), "--ros-args", "-r", "__ns:=/layout_test"], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        started = time.monotonic()
        lines = []
        while time.monotonic() - started < 180:  # a fresh install compiles the solver first
            line = node.stdout.readline()
            if not line:
                break
            lines.append(line)
            if "streaming" in line:
                break
        assert any("streaming" in line for line in lines), "".join(lines)
        node.send_signal(signal.SIGINT)
        output, _ = node.communicate(timeout=30)
    finally:
        if node.poll() is None:
            node.kill()
    assert node.returncode == 0, "".join(lines) + output
    assert "Traceback" not in output, output
