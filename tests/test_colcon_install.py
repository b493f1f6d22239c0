"""The packages as a ROS 2 workspace: ``colcon build``, then the nodes as ``ros2 run`` starts them.

One ``colcon build`` per module into a temporary workspace; every node is then started through
``install/<pkg>/lib/<pkg>/<exe>`` in a shell that sourced ``install/setup.sh`` (what ``ros2 run``
executes), on rclpy with Fast DDS on loopback, in an own ROS_DOMAIN_ID. The processes synchronise
on their READY lines, their JSON result lines and their exits, never on sleeps.

Also: every package.xml declares what its Python code imports, under the rosdep key, and the
launch file's bag-folder decision (``spline_stack.launch_support``).
"""
from __future__ import annotations

import ast
import json
import re
import subprocess
import sys
import time
import types
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "helpers"))

from colcon_ws import PACKAGES, REPO, Node, Workspace, build, colcon_executable, ros_env, sourced  # noqa: E402

from spline_msgs_py.bag import read_messages, summary  # noqa: E402
from spline_msgs_py.msg import deserialize  # noqa: E402
from spline_stack.launch_support import BagPathError, default_bag_name, resolve_bag_path  # noqa: E402

SRC = REPO / "src"
NODES = {  # ros2 run <package> <executable>
    "recorder": ("spline_stack", "recorder_node"),
    "reference": ("spline_controller", "reference_node"),
    "controller": ("spline_controller", "controller_node"),
    "plant": ("spline_plant", "plant_node"),
}
STARTUP_S = 60.0


# ---------------------------------------------------------------------------------- the build

@pytest.fixture(scope="module")
def workspace(tmp_path_factory) -> Workspace:
    if colcon_executable() is None:
        pytest.fail("colcon is not installed: the environment needs colcon-core and colcon-ros")
    t0 = time.monotonic()
    ws, res = build(tmp_path_factory.mktemp("colcon_ws"))
    assert res.returncode == 0, f"colcon build failed:\n{res.stdout[-4000:]}\n{res.stderr[-4000:]}"
    print(f"colcon build: {time.monotonic() - t0:.1f} s")
    return ws


def test_install_has_every_node_executable_and_the_launch_file(workspace):
    for package, exe in NODES.values():
        path = workspace.executable(package, exe)
        assert path.is_file(), f"{path} missing: `ros2 run {package} {exe}` would fail"
        assert path.stat().st_mode & 0o111, f"{path} is not executable"
    share = workspace.install / "spline_stack" / "share" / "spline_stack"
    assert (share / "launch" / "stack.launch.py").is_file()
    for package in PACKAGES:
        assert (workspace.install / package / "share" / package / "package.xml").is_file()
        # the ament index entry `ros2 run` / `ros2 pkg` look packages up by
        assert (workspace.install / package / "share" / "ament_index" / "resource_index" / "packages" / package).is_file()


def test_sourced_workspace_imports_the_installed_packages_on_rclpy(workspace):
    code = ("import json, spline_msgs_py, spline_plant, spline_controller, spline_stack\n"
            "from spline_msgs_py import runtime\n"
            "from spline_stack.scenario import scenario_path\n"
            "print(json.dumps({'backend': runtime.BACKEND, 'scenario': str(scenario_path('intro_spline_adaptive')),"
            " **{m.__name__: m.__file__ for m in (spline_msgs_py, spline_plant, spline_controller, spline_stack)}}))")
    res = subprocess.run(sourced(workspace, sys.executable, "-c", code), capture_output=True, text=True,
                         env=ros_env(), timeout=120)
    assert res.returncode == 0, res.stderr[-3000:]
    got = json.loads(res.stdout.strip().splitlines()[-1])
    assert got["backend"] == "rclpy"
    for package in PACKAGES:
        assert Path(got[package]).is_relative_to(workspace.install / package), (package, got[package])
    # shipped scenarios are found by name in the installed spline_stack, not in the source tree
    assert Path(got["scenario"]).is_relative_to(workspace.install / "spline_stack"), got["scenario"]


# ---------------------------------------------------------------------- the stack, as ros2 run

_CODE_OBJECT = re.compile(r"^# code object from '?(?P<path>[^']+?)'?$")
_OWN = re.compile(r"/(spline_msgs_py|spline_plant|spline_controller|spline_stack)/")


def loaded_own_modules(verbose_stderr: str) -> list[str]:
    """Paths of the project's modules a ``PYTHONVERBOSE=1`` process loaded (source or bytecode)."""
    paths = []
    for line in verbose_stderr.splitlines():
        m = _CODE_OBJECT.match(line)
        if m and _OWN.search(m["path"]) and "__editable__" not in m["path"]:
            paths.append(m["path"])
    return paths


def test_lockstep_stack_from_installed_executables_records_every_message(workspace, tmp_path):
    bag = tmp_path / "bag"
    # PYTHONVERBOSE: each process logs every module file it loads, so the test sees which code ran
    env = ros_env(PYTHONVERBOSE="1")
    run = {"scenario": "intro_spline_adaptive", "mode": "lockstep", "duration": "1.0"}
    nodes: dict[str, Node] = {}

    def start(name: str, **params: object) -> Node:
        package, exe = NODES[name]
        nodes[name] = Node(workspace, package, exe, {**run, **params}, env, tmp_path / f"{name}.log")
        return nodes[name]

    codes: dict[str, int] = {}
    try:
        start("recorder", bag=bag).expect("READY", STARTUP_S)
        # the plant first: it publishes its description, which the controller and reference build from
        plant = start("plant", wait_for_subscribers=3, wait_for_command_publishers=1, startup_timeout=STARTUP_S)
        start("reference", ready_subscribers=2)
        start("controller", ready_command_subscribers=2, ready_reference_publishers=1)
        nodes["reference"].expect("READY", STARTUP_S)
        nodes["controller"].expect("READY", STARTUP_S)
        plant.expect('{"plant_done"', STARTUP_S + 60)
        codes["plant"] = plant.wait(30)
        # then what the launchers do: controller and reference (SIGINT), the recorder last
        for name in ("controller", "reference", "recorder"):
            codes[name] = nodes[name].stop()
    finally:
        for n in nodes.values():
            n.kill()

    def result(name: str, key: str) -> dict:
        for line in reversed(nodes[name].output):
            if line.startswith("{") and key in line:
                return json.loads(line)[key]
        raise AssertionError(f"{name}: no {key} line; stdout {nodes[name].output[-5:]}; stderr:\n"
                             f"{nodes[name].stderr()}")

    # a clean SIGINT shutdown of every node, as Ctrl-C in `ros2 run` gives
    assert codes == {"plant": 0, "controller": 0, "reference": 0, "recorder": 0}, {
        name: nodes[name].stderr(1500) for name, c in codes.items() if c != 0}
    plant_done = result("plant", "plant_done")
    recorder_done = result("recorder", "recorder_done")
    # the processes ran the installed modules on the rclpy runtime, nothing from the source tree
    for name, n in nodes.items():
        loaded = loaded_own_modules(n.log.read_text())
        package, exe = NODES[name]
        assert any(p.endswith(f"/{package}/nodes/{exe}.py") for p in loaded), (name, loaded[:5])
        outside = [p for p in loaded if not Path(p).is_relative_to(workspace.install)]
        assert not outside, (name, outside[:5])
        assert any(p.endswith("/spline_msgs_py/runtime/_rclpy.py") for p in loaded), name
        assert not any("/spline_msgs_py/runtime/cyclone/" in p for p in loaded), name
    # every message published is in the bag
    counts = {k: v.message_count for k, v in summary(bag).topics.items()}
    assert plant_done["states_published"] == 1001 and plant_done["steps"] == 1000
    assert plant_done["deadline_misses"] == 0 and plant_done["safe_steps"] == 0
    assert counts["/plant/state"] == counts["/clock"] == 1001
    t = [deserialize(m.data, m.type_name).data[0] for m in read_messages(bag, ["/plant/state"])]
    assert len(t) == 1001 and max(abs(tk - k * 0.001) for k, tk in enumerate(t)) < 1e-12  # in order, each once
    # lockstep: one command per state; the reference node sends r(t_k) and the lookahead r(t_k+1)
    assert counts["/controller/command"] == 1001
    assert counts["/reference"] == 1002
    assert {t: recorder_done.get(t, 0) for t in {*counts, *recorder_done}} == {
        t: counts.get(t, 0) for t in {*counts, *recorder_done}}


# ------------------------------------------------------------------ package.xml dependencies

#: Third-party top-level module -> its rosdep key (ROS 2 packages are their own key).
ROSDEP_KEYS = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    # rosdep has no key for the `mcap` package itself; mcap-ros2-support (pip) requires it
    "mcap": "mcap-ros2-support",
    "mcap_ros2": "mcap-ros2-support",
    "rosbags": "python3-rosbags-pip",
    "numba": "python3-numba",
    # optional (imported under an ImportError guard): bag chunk decompression, Dask sweeps
    "zstandard": "python3-zstandard",
    "lz4": "python3-lz4",
    "distributed": "python3-distributed",
    "rclpy": "rclpy",
    "builtin_interfaces": "builtin_interfaces",
    "diagnostic_msgs": "diagnostic_msgs",
    "geometry_msgs": "geometry_msgs",
    "rcl_interfaces": "rcl_interfaces",
    "rosgraph_msgs": "rosgraph_msgs",
    "std_msgs": "std_msgs",
    "launch": "launch",
    "launch_ros": "launch_ros",
}
#: Imported but deliberately not a ROS dependency.
NOT_ROS_DEPENDENCIES = {
    "cyclonedds": "the DDS adapter backend for hosts without ROS 2; a ROS 2 install runs on rclpy",
}
#: Declared run dependencies that are used without being imported.
USED_NOT_IMPORTED = {
    "spline_stack": {"ros2bag": "launch/stack.launch.py runs `ros2 bag record`",
                     "rosbag2_storage_mcap": "... with `-s mcap`"},
}
_GUARDS = {"ImportError", "ModuleNotFoundError", "Exception", "BaseException"}


def _catches_import_error(handlers: list[ast.ExceptHandler]) -> bool:
    for h in handlers:
        if h.type is None:
            return True
        kinds = h.type.elts if isinstance(h.type, ast.Tuple) else [h.type]
        if any(isinstance(k, ast.Name) and k.id in _GUARDS for k in kinds):
            return True
    return False


def top_level_imports(tree: ast.AST) -> list[tuple[str, bool, int]]:
    """``(top-level module, optional, line)`` of every absolute import; optional = inside a ``try``
    whose handlers catch ImportError (the code has a fallback without it)."""
    out: list[tuple[str, bool, int]] = []

    def visit(node: ast.AST, optional: bool) -> None:
        if isinstance(node, ast.Try):
            inner = optional or _catches_import_error(node.handlers)
            for c in node.body:
                visit(c, inner)
            for c in [*node.handlers, *node.orelse, *node.finalbody]:
                visit(c, optional)
            return
        if isinstance(node, ast.Import):
            out.extend((a.name.split(".")[0], optional, node.lineno) for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append((node.module.split(".")[0], optional, node.lineno))
        for c in ast.iter_child_nodes(node):
            visit(c, optional)

    visit(tree, False)
    return out


def package_sources(package: str) -> list[Path]:
    """The package's Python code: its modules and its launch files (not setup.py: build tooling)."""
    root = SRC / package
    return sorted(p for p in root.rglob("*.py")
                  if p.name != "setup.py" and not any(part.endswith(".egg-info") or part in ("build", "__pycache__")
                                                      for part in p.relative_to(root).parts))


def declared_run_dependencies(package: str) -> set[str]:
    root = ET.parse(SRC / package / "package.xml").getroot()
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == package
    assert root.findtext("export/build_type") == "ament_python"
    return {e.text.strip() for tag in ("exec_depend", "depend") for e in root.iter(tag)}


@pytest.mark.parametrize("package", PACKAGES)
def test_package_xml_declares_every_import_under_its_rosdep_key(package):
    required: dict[str, list[str]] = {}
    optional: set[str] = set()
    unknown = []
    for path in package_sources(package):
        for module, is_optional, line in top_level_imports(ast.parse(path.read_text(), str(path))):
            if module in sys.stdlib_module_names or module == "__future__" or module == package:
                continue
            if module in NOT_ROS_DEPENDENCIES:
                continue
            key = module if module in PACKAGES else ROSDEP_KEYS.get(module)
            where = f"{path.relative_to(SRC)}:{line}"
            if key is None:
                unknown.append(f"{module} ({where})")
            elif is_optional:
                optional.add(key)
            else:
                required.setdefault(key, []).append(where)
    assert not unknown, f"imports without a rosdep key in ROSDEP_KEYS: {unknown}"
    declared = declared_run_dependencies(package)
    missing = {k: w[:3] for k, w in required.items() if k not in declared}
    assert not missing, f"{package}/package.xml lacks <exec_depend> for {missing}"
    extra = declared - set(required) - optional - set(USED_NOT_IMPORTED.get(package, {}))
    assert not extra, f"{package}/package.xml declares {sorted(extra)}, which its code does not import"


def test_import_scan_sees_guarded_lazy_and_conditional_imports():
    tree = ast.parse("import os\n"
                     "try:\n    import numba\nexcept ImportError:\n    numba = None\n"
                     "if BACKEND == 'rclpy':\n    from rclpy.node import Node\n"
                     "def f():\n    from mcap.reader import make_reader\n"
                     "    try:\n        import yaml\n    except ValueError:\n        pass\n"
                     "from . import sibling\n")
    assert [(m, o) for m, o, _ in top_level_imports(tree)] == [
        ("os", False), ("numba", True), ("rclpy", False), ("mcap", False), ("yaml", False)]


# -------------------------------------------------------------- the launch file's bag folder

def test_bag_path_default_is_a_fresh_name_even_when_that_name_exists(tmp_path):
    when = time.mktime((2024, 5, 6, 7, 8, 9, 0, 0, -1))
    first = resolve_bag_path("", "intro_spline_adaptive", "lockstep", root=tmp_path, when=when)
    assert first == tmp_path / "intro_spline_adaptive_lockstep_20240506_070809"
    assert not first.exists()
    first.mkdir()
    second = resolve_bag_path("", "intro_spline_adaptive", "lockstep", root=tmp_path, when=when)
    assert second == tmp_path / "intro_spline_adaptive_lockstep_20240506_070809_2"
    second.mkdir()
    assert resolve_bag_path("  ", "intro_spline_adaptive", "lockstep", root=tmp_path, when=when).name.endswith("_3")
    # a scenario given as a file path is named by its stem
    assert default_bag_name("/x/y/my_case.yaml", "realtime", when) == "my_case_realtime_20240506_070809"
    # the bag root need not exist yet (ros2 bag creates the folders)
    assert resolve_bag_path("", "s", "m", root=tmp_path / "new", when=when).parent == tmp_path / "new"


def test_bag_path_explicit_existing_folder_fails_naming_it(tmp_path):
    (tmp_path / "run1").mkdir()
    with pytest.raises(BagPathError, match=r"run1 already exists"):
        resolve_bag_path(str(tmp_path / "run1"), "intro_spline_adaptive", "realtime")
    (tmp_path / "file").write_text("")
    with pytest.raises(BagPathError, match="already exists"):
        resolve_bag_path(str(tmp_path / "file"), "s", "m")
    with pytest.raises(BagPathError, match="not a directory"):
        resolve_bag_path(str(tmp_path / "file" / "sub" / "run"), "s", "m")
    assert resolve_bag_path(str(tmp_path / "a" / "run2"), "s", "m") == tmp_path / "a" / "run2"


class _Action:
    """Stand-in for a ``launch`` action or substitution: keeps its arguments."""

    def __init__(self, *args, **kwargs):  # noqa: ANN002, ANN003
        self.args, self.kwargs = args, kwargs


def _load_launch_file(monkeypatch) -> types.ModuleType:
    """stack.launch.py with stand-ins for ``launch`` / ``launch_ros`` (not installable here)."""
    fake = {name: types.ModuleType(name) for name in
            ("launch", "launch.actions", "launch.event_handlers", "launch.substitutions", "launch_ros",
             "launch_ros.actions")}
    fake["launch"].LaunchDescription = _Action
    for name in ("DeclareLaunchArgument", "ExecuteProcess", "LogInfo", "OpaqueFunction", "RegisterEventHandler",
                 "Shutdown"):
        setattr(fake["launch.actions"], name, type(name, (_Action,), {}))
    fake["launch.event_handlers"].OnProcessExit = type("OnProcessExit", (_Action,), {})
    fake["launch.substitutions"].LaunchConfiguration = type("LaunchConfiguration", (_Action,), {})
    fake["launch_ros.actions"].Node = type("Node", (_Action,), {})
    for name, mod in fake.items():
        monkeypatch.setitem(sys.modules, name, mod)
    path = SRC / "spline_stack" / "launch" / "stack.launch.py"
    module = types.ModuleType("stack_launch")
    module.__file__ = str(path)
    exec(compile(path.read_text(), str(path), "exec"), module.__dict__)  # noqa: S102 - the project's own file
    return module


def _launch(module: types.ModuleType, **arguments: str) -> list[_Action]:
    """The actions the launch file yields for ``ros2 launch ... name:=value``."""
    (entities,) = module.generate_launch_description().args
    config = {e.args[0]: e.kwargs["default_value"] for e in entities if type(e).__name__ == "DeclareLaunchArgument"}
    config.update(arguments)
    (opaque,) = [e for e in entities if type(e).__name__ == "OpaqueFunction"]
    context = types.SimpleNamespace(launch_configurations=config)
    return opaque.kwargs["function"](context)


def test_launch_file_records_to_a_fresh_folder_or_fails_before_starting_anything(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    module = _load_launch_file(monkeypatch)
    (tmp_path / "bags").mkdir()
    (tmp_path / "bags" / "taken").mkdir()
    with pytest.raises(BagPathError, match="taken already exists"):
        _launch(module, bag="bags/taken")
    actions = _launch(module, mode="lockstep")
    (record,) = [a for a in actions if type(a).__name__ == "ExecuteProcess"]
    cmd = record.kwargs["cmd"]
    assert cmd[:5] == ["ros2", "bag", "record", "-s", "mcap"]
    out = Path(cmd[cmd.index("-o") + 1])
    assert out.parent == Path("bags") and out.name.startswith("intro_spline_adaptive_lockstep_")
    assert not out.exists()
    nodes = {a.kwargs["name"]: a for a in actions if type(a).__name__ == "Node"}
    assert {n: (a.kwargs["package"], a.kwargs["executable"]) for n, a in nodes.items()} == {
        n: NODES[n] for n in ("plant", "controller", "reference")}
    (plant_params,) = nodes["plant"].kwargs["parameters"]
    assert plant_params["wait_for_subscribers"] == 3 and plant_params["wait_for_command_publishers"] == 1
    assert plant_params["mode"] == "lockstep"
    (handler,) = [a for a in actions if type(a).__name__ == "RegisterEventHandler"]
    assert handler.args[0].kwargs["target_action"] is nodes["plant"]
    # an explicit new folder is used as given
    actions = _launch(module, bag="bags/new_run")
    (record,) = [a for a in actions if type(a).__name__ == "ExecuteProcess"]
    assert "bags/new_run" in record.kwargs["cmd"]
