"""Packaging for a real install: setup.py and package.xml declare every import, the launch file starts the stack
with the installed executables, and a plain ``pip install`` into a fresh venv gives entry points that start.

What the code imports is read from its source (``ast``), and which distribution provides a module from this venv's
metadata (:func:`importlib.metadata.packages_distributions`), so neither side is a list kept by hand.
"""

from __future__ import annotations

import ast
import functools
import importlib.util
import re
import shutil
import signal
import subprocess
import sys
import time
import uuid
import xml.etree.ElementTree as ET
from importlib.metadata import packages_distributions
from pathlib import Path
from typing import Any

import pytest
from ros_helpers import ros_env

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "pg_sim_ros"
OUR_PACKAGES = ("pg_sim_ros", "pg_analysis")
LAUNCH_FILE = ROOT / "launch" / "pg_sim_stack.launch.py"
#: What ``pip install`` needs of the repository (copied, so that the build leaves nothing in the work tree).
SOURCES = ("package.xml", "setup.py", "setup.cfg", "resource", "pg_sim_ros", "pg_analysis", "config", "launch")
PIP_TIMEOUT_S = 900.0
#: Longest wait (s) for a node's first log line from a fresh install (imports, and the recorder's bag writer).
START_TIMEOUT_S = 120.0


def _setup_keywords() -> dict[str, Any]:
    """The literal keyword arguments of the ``setup()`` call of setup.py."""
    tree = ast.parse((ROOT / "setup.py").read_text(encoding="utf-8"))
    call = next(node for node in ast.walk(tree)
                if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "setup")
    found = {}
    for keyword in call.keywords:
        try:
            found[keyword.arg] = ast.literal_eval(keyword.value)
        except ValueError:  # computed (glob, f-strings): not needed here
            pass
    return found


def _name(requirement: str) -> str:
    """The normalised distribution name of a requirement (``dask[distributed]>=2024.1`` -> ``dask``)."""
    return re.sub(r"[-_.]+", "-", re.match(r"[A-Za-z0-9_.\-]+", requirement).group()).lower()


#: Standard-library packages of later Python versions, imported where present (``compression.zstd``: 3.14).
NEWER_STDLIB = frozenset({"compression"})


def _imports(paths: list[Path]) -> dict[str, bool]:
    """The top-level modules imported by the files ``paths``: ``{module: imported at a module's top level}``
    (False when only inside functions, i.e. lazily, where an optional extra may provide it)."""
    found: dict[str, bool] = {}
    for path in paths:
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        top = {id(node) for node in tree.body}
        top |= {id(n) for node in tree.body if isinstance(node, (ast.If, ast.Try)) for n in ast.walk(node)}
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                module = name.split(".")[0]
                found[module] = found.get(module, False) or id(node) in top
    return {module: eager for module, eager in found.items()
            if module not in sys.stdlib_module_names | NEWER_STDLIB and module not in OUR_PACKAGES
            and module != "__future__"}


def _code_files() -> list[Path]:
    return [path for package in OUR_PACKAGES for path in sorted((ROOT / package).rglob("*.py"))]


@functools.cache
def _distributions(module: str) -> set[str]:
    """The normalised names of the installed distributions providing ``module`` (its own name if none is)."""
    return {_name(d) for d in _providers().get(module, [module])}


@functools.cache
def _providers() -> dict[str, list[str]]:
    return packages_distributions()


def _is_ros(module: str) -> bool:
    """A ROS 2 package (a ``ros-*`` wheel here, or launch / launch_ros, which only a ROS install has)."""
    return module in ("launch", "launch_ros") or any(d.startswith("ros-") for d in _distributions(module))


# --- declared dependencies ---------------------------------------------------------------------------------

def test_setup_py_declares_every_third_party_import() -> None:
    keywords = _setup_keywords()
    required = {_name(r) for r in keywords["install_requires"]}
    extras = {_name(r) for group in keywords["extras_require"].values() for r in group}
    imports = _imports(_code_files())
    assert {"numpy", "rosbags", "mcap", "rclpy"} <= set(imports), sorted(imports)   # the scan sees them
    missing = {module: sorted(_distributions(module)) for module, eager in imports.items() if not _is_ros(module)
               and not _distributions(module) & (required if eager else required | extras)}
    assert not missing, f"imports not declared in setup.py (install_requires, or extras for lazy ones): {missing}"
    ros = {_name(r) for r in keywords["extras_require"]["ros"]}
    assert all(name.startswith("ros-jazzy-") for name in ros), ros   # never the unprefixed (Kilted) names


def test_package_xml_declares_every_ros_package_imported() -> None:
    exec_depends = {e.text for e in ET.parse(ROOT / "package.xml").getroot().findall("exec_depend")}
    ros = {module for module in _imports(_code_files() + [LAUNCH_FILE]) if _is_ros(module)}
    assert {"rclpy", "rcl_interfaces", "launch", "launch_ros"} <= ros, sorted(ros)
    assert ros <= exec_depends, f"imported, not exec_depend in package.xml: {sorted(ros - exec_depends)}"


# --- the launch file ---------------------------------------------------------------------------------------

def _calls(tree: ast.AST, name: str) -> list[ast.Call]:
    return [node for node in ast.walk(tree) if isinstance(node, ast.Call) and getattr(node.func, "id", None) == name]


def test_launch_file_declares_its_arguments_and_starts_installed_executables() -> None:
    tree = ast.parse(LAUNCH_FILE.read_text(encoding="utf-8"))
    functions = [node.name for node in tree.body if isinstance(node, ast.FunctionDef)]
    assert "generate_launch_description" in functions
    arguments = {ast.literal_eval(call.args[0]) for call in _calls(tree, "DeclareLaunchArgument")}
    assert arguments == {"namespace", "params_file", "bag", "loopback_only"}
    used = {ast.literal_eval(call.args[0]) for call in _calls(tree, "LaunchConfiguration")}
    assert used == arguments, "a declared argument is unused, or an undeclared one is read"
    executables = {ast.literal_eval(k.value) for call in _calls(tree, "Node") for k in call.keywords
                   if k.arg == "executable"}
    assert executables == {"simulator", "analyzer", "recorder"}
    scripts = {entry.split("=")[0].strip() for entry in _setup_keywords()["entry_points"]["console_scripts"]}
    assert executables <= scripts, f"not console scripts of setup.py: {sorted(executables - scripts)}"
    # loopback_only: the profile under both variable names, and the discovery range that applies it as written
    variables = {ast.literal_eval(call.args[0]) for call in _calls(tree, "SetEnvironmentVariable")}
    assert variables == {"FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE",
                         "ROS_AUTOMATIC_DISCOVERY_RANGE"}


class _Recorded:
    """Stand-in for a launch class: keeps its arguments (used only where launch is not installed)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args, self.kwargs = args, kwargs


def _stub_launch(monkeypatch: pytest.MonkeyPatch) -> None:
    """Install recording stand-ins for the launch and launch_ros names the launch file imports."""
    import types

    names = {"launch": ["LaunchDescription"], "launch.actions": ["DeclareLaunchArgument", "SetEnvironmentVariable"],
             "launch.conditions": ["IfCondition", "LaunchConfigurationEquals", "LaunchConfigurationNotEquals"],
             "launch.substitutions": ["LaunchConfiguration", "PathJoinSubstitution"],
             "launch_ros.actions": ["Node"], "launch_ros.substitutions": ["FindPackageShare"]}
    for module, classes in {**names, "launch_ros": []}.items():
        stub = types.ModuleType(module)
        for cls in classes:
            setattr(stub, cls, type(cls, (_Recorded,), {}))
        monkeypatch.setitem(sys.modules, module, stub)


def test_generate_launch_description_builds_the_stack(monkeypatch: pytest.MonkeyPatch) -> None:
    """Run ``generate_launch_description()`` (with recording stand-ins where launch is not installed, as with the
    PyPI wheels) and check what it builds: three nodes of the package in the ``namespace`` argument with the
    params file, the recorder's output from ``bag`` only when given."""
    if importlib.util.find_spec("launch_ros") is None:
        _stub_launch(monkeypatch)
    else:
        pytest.skip("launch_ros is installed: test_launch_file_runs_the_stack runs the real launch")
    spec = importlib.util.spec_from_file_location("pg_sim_stack_launch", LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    (entities,) = description.args
    nodes = [e for e in entities if type(e).__name__ == "Node"]
    assert sorted(n.kwargs["executable"] for n in nodes) == ["analyzer", "recorder", "recorder", "simulator"]
    for node in nodes:
        assert node.kwargs["package"] == PACKAGE
        assert node.kwargs["namespace"].args == ("namespace",)
        assert node.kwargs["parameters"][0].args == ("params_file",)
    recorders = {type(n.kwargs["condition"]).__name__: n for n in nodes if n.kwargs["executable"] == "recorder"}
    assert {name: node.kwargs["condition"].args for name, node in recorders.items()} == {
        "LaunchConfigurationEquals": ("bag", ""), "LaunchConfigurationNotEquals": ("bag", "")}
    assert len(recorders["LaunchConfigurationEquals"].kwargs["parameters"]) == 1   # no bag: the recorder's default
    _, output = recorders["LaunchConfigurationNotEquals"].kwargs["parameters"]
    assert output["output"].args == ("bag",)


def test_launch_file_runs_the_stack(tmp_path: Path) -> None:
    """Where ``ros2 launch`` and launch_ros are found (a sourced ROS 2 install with pg_sim_ros built): the stack
    runs, records a bag and stops on SIGINT. Skipped with the PyPI wheels, which have neither (ROS_NOTES.md)."""
    ros2 = shutil.which("ros2")
    if ros2 is None or importlib.util.find_spec("launch_ros") is None:
        pytest.skip("no ros2 CLI / launch_ros (not on PyPI): the launch file is checked by the tests above")
    bag = tmp_path / "stack_bag"
    process = subprocess.Popen([ros2, "launch", PACKAGE, LAUNCH_FILE.name, f"namespace:=launch_{uuid.uuid4().hex[:8]}",
                                f"bag:={bag}"], env=ros_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True)
    try:
        end = time.monotonic() + 240    # the simulator's start-up, then a few batches
        while time.monotonic() < end and process.poll() is None and not any(bag.glob("*.mcap")):
            time.sleep(1)
        time.sleep(5)
    finally:
        process.send_signal(signal.SIGINT)
        output, _ = process.communicate(timeout=60)
    assert (bag / "metadata.yaml").is_file(), output[-4000:]
    assert "Traceback" not in output, output[-4000:]


# --- a plain pip install into a fresh venv ------------------------------------------------------------------

@pytest.fixture(scope="module")
def fresh_install(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh venv with ``pip install <copy of the repository>`` and the ROS 2 wheels (as requirements.txt names
    them, pinned by it as constraints, so that pip's cache serves them); its ``bin`` folder."""
    base = tmp_path_factory.mktemp("pip_install")
    source = base / "src"
    for name in SOURCES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, source / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info"))
        else:
            source.mkdir(exist_ok=True)
            shutil.copy2(path, source / name)
    requirements = ROOT / "requirements.txt"
    ros = [line.split("==")[0] for line in requirements.read_text().splitlines() if line.startswith("ros-jazzy-")]
    venv = base / "venv"
    for args in ([sys.executable, "-m", "venv", str(venv)],
                 [str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
                  "-c", str(requirements), *ros, str(source)]):
        result = subprocess.run(args, capture_output=True, text=True, timeout=PIP_TIMEOUT_S, check=False, cwd=base)
        assert result.returncode == 0, f"{' '.join(args)} exited {result.returncode}\n{result.stderr[-4000:]}"
    return venv / "bin"


def _console_scripts() -> dict[str, str]:
    """setup.py's console scripts: ``{name: module}``."""
    return {name.strip(): target.split(":")[0].strip() for name, target in
            (entry.split("=") for entry in _setup_keywords()["entry_points"]["console_scripts"])}


#: How each node's entry point is shown to start: a start-up parameter out of range is refused with exit code 2
#: and one line naming it, after every import and rclpy.init (an ImportError would be a traceback instead).
BAD_START_UP = {"pg_sim_ros.nodes.simulator": ("batch_size:=0", "batch_size"),
                "pg_sim_ros.nodes.analyzer": ("spectrum.nperseg:=0", "spectrum.nperseg"),
                "pg_sim_ros.nodes.recorder": ("compression:=bogus", "compression")}


def _run(args: list[str], timeout: float = START_TIMEOUT_S) -> subprocess.CompletedProcess[str]:
    return subprocess.run(args, env=ros_env(), capture_output=True, text=True, timeout=timeout, check=False)


@pytest.mark.slow
def test_pip_install_every_entry_point_starts(fresh_install: Path, tmp_path: Path) -> None:
    scripts = _console_scripts()
    assert set(scripts.values()) == {"pg_sim_ros.apps.cli", *BAD_START_UP, "pg_sim_ros.nodes.replay"}
    installed = {path.name for path in fresh_install.iterdir()}
    assert set(scripts) <= installed, f"entry points not installed: {sorted(set(scripts) - installed)}"
    for name, module in scripts.items():
        executable = str(fresh_install / name)
        if module in BAD_START_UP:
            parameter, key = BAD_START_UP[module]
            result = _run([executable, "--ros-args", "-r", f"__ns:=/pip_{uuid.uuid4().hex[:8]}", "-p", parameter])
            assert result.returncode == 2 and key in result.stderr, f"{name}: {result.stderr[-3000:]}"
        else:
            result = _run([executable, "--help"])
            assert result.returncode == 0 and "usage" in result.stdout, f"{name}: {result.stderr[-3000:]}"
        assert "Traceback" not in result.stderr, f"{name}:\n{result.stderr[-3000:]}"
    info = _run([str(fresh_install / "pgsim"), "info", "--json"])
    assert info.returncode == 0 and '"mesh_hz": 192.0' in info.stdout, info.stderr[-3000:]
    # the recorder writes a bag (rosbags, mcap) from the install, and stops cleanly on SIGINT
    bag = tmp_path / "pip_bag"
    recorder = subprocess.Popen([str(fresh_install / "pg-recorder-node"), "--ros-args", "-r",
                                 f"__ns:=/pip_{uuid.uuid4().hex[:8]}", "-p", f"output:={bag}"],
                                env=ros_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        lines = []
        end = time.monotonic() + START_TIMEOUT_S
        # the last line of its start-up ("recording <topics> into <bag>"), not the per-topic ones before it
        while time.monotonic() < end and not any(" into " in line for line in lines):
            line = recorder.stdout.readline()
            if not line:
                break
            lines.append(line)
    finally:
        recorder.send_signal(signal.SIGINT)
        output, _ = recorder.communicate(timeout=60)
    assert recorder.returncode == 0, "".join(lines) + output
    assert (bag / "metadata.yaml").is_file(), "".join(lines) + output
    assert "Traceback" not in output
