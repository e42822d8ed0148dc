"""The workspace: packages, environment script, lint, parameter file and robot-PC image."""

from __future__ import annotations

import ast
import math
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parent.parent
VENV_BIN = REPO / ".venv" / "bin"
PACKAGES = sorted(p.parent.name for p in REPO.glob("*/package.xml"))
PYTHON_PACKAGES = [p for p in PACKAGES if (REPO / p / "setup.py").exists()]
# The node executables docs/design.md names, by package.
NODE_EXECUTABLES = {
    "snake_gait": ["gait_planner"],
    "snake_sim": ["kinematic_sim"],
    "snake_driver": ["bus_driver", "bus_emulator"],
    "snake_record": ["recorder", "player"],
    "snake_view": ["live_view"],
}
# Top-level Python imports -> the rosdep key that provides them.
ROSDEP_OF_IMPORT = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "clarabel": "python3-clarabel",
    "matplotlib": "python3-matplotlib",
    "yaml": "python3-yaml",
    "serial": "python3-serial",
    "mcap": "python3-mcap",
    "foxglove": "python3-foxglove-sdk",
    "zstandard": "python3-zstandard",
    "lz4": "python3-lz4",
    "rclpy": "rclpy",
    "ament_index_python": "ament_index_python",
    "pytest": "python3-pytest",
    "hypothesis": "python3-hypothesis",
    "rosbags": "python3-rosbags",
    "websockets": "python3-websockets",
}
# A package's testing.py holds fixtures for test/ folders: its imports are test dependencies.
TEST_HELPERS = "testing.py"
STDLIB = set(sys.stdlib_module_names)


def manifest(package: str) -> ET.Element:
    return ET.parse(REPO / package / "package.xml").getroot()


def dependencies(package: str, tags=("depend", "exec_depend", "build_depend", "buildtool_depend")):
    root = manifest(package)
    return {e.text.strip() for tag in tags for e in root.findall(tag)}


def declared_test_dependencies(package: str) -> set[str]:
    return dependencies(package) | dependencies(package, ("test_depend",))


def console_scripts(package: str) -> dict[str, str]:
    """entry_points console_scripts of a setup.py, read without running it."""
    tree = ast.parse((REPO / package / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == "entry_points":
            entry_points = ast.literal_eval(node.value)
            return dict(
                (part.strip() for part in line.split("=", 1))
                for line in entry_points.get("console_scripts", [])
            )
    return {}


def imported_top_levels(package: str, folder: str | None = None) -> set[str]:
    names = set()
    if folder is None:
        sources = [s for s in (REPO / package / package).rglob("*.py") if s.name != TEST_HELPERS]
    else:
        sources = [
            *(REPO / package / folder).rglob("*.py"),
            REPO / package / package / TEST_HELPERS,
        ]
    for source in (s for s in sources if s.exists()):
        for node in ast.walk(ast.parse(source.read_text())):
            if isinstance(node, ast.Import):
                names |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    if folder is not None:  # a test module importing another of its folder's
        names -= {p.stem for p in (REPO / package / folder).glob("*.py")}
    return names - STDLIB - {package}


def sourced(command: str, shell: str = "bash", env: dict | None = None) -> str:
    """Run command in shell after sourcing ros2_ws/setup.sh from a clean environment."""
    base = {"HOME": os.environ.get("HOME", "/root"), "PATH": "/usr/bin:/bin"}
    base.update(env or {})
    result = subprocess.run(
        [shell, "-c", f". ros2_ws/setup.sh && {command}"],
        cwd=REPO,
        env=base,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr + result.stdout
    return result.stdout


def test_layout_has_every_package_of_the_design():
    expected = {"snake_msgs", "snake_common", "snake_gait", "snake_sim", "snake_driver"}
    expected |= {"snake_record", "snake_analysis", "snake_view"}
    assert expected <= set(PACKAGES)
    for folder in ("ros2_ws", "docker", "tests", "docs", "benchmarks", ".ci"):
        assert (REPO / folder).is_dir(), folder
    assert (REPO / "ros2_ws" / "setup.sh").is_file()


@pytest.mark.parametrize("package", PACKAGES)
def test_package_xml_is_format_3_and_names_its_folder(package):
    root = manifest(package)
    assert root.get("format") == "3"
    assert root.findtext("name") == package
    assert root.findtext("license")
    assert root.find("maintainer").get("email")
    build_type = root.find("export/build_type").text
    assert build_type == ("ament_cmake" if package == "snake_msgs" else "ament_python")


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_ament_python_package_has_marker_setup_cfg_and_true_rosdep_keys(package):
    folder = REPO / package
    assert (folder / "resource" / package).is_file()
    assert f"$base/lib/{package}" in (folder / "setup.cfg").read_text()
    deps = dependencies(package)
    missing = []
    for name in sorted(imported_top_levels(package)):
        key = ROSDEP_OF_IMPORT.get(name, name)
        if key not in deps:
            missing.append(f"import {name} needs <exec_depend>{key}</exec_depend>")
    assert not missing, f"{package}/package.xml: " + "; ".join(missing)


TESTED_PACKAGES = [p for p in PYTHON_PACKAGES if (REPO / p / "test").is_dir()]


@pytest.mark.parametrize("package", TESTED_PACKAGES)
def test_a_packages_unit_tests_need_only_what_its_manifest_declares(package):
    """colcon test on the robot PC runs test/ with what rosdep installed for the manifest."""
    deps = declared_test_dependencies(package)
    assert "python3-pytest" in deps
    missing = [
        f"import {name} needs <test_depend>{ROSDEP_OF_IMPORT.get(name, name)}</test_depend>"
        for name in sorted(imported_top_levels(package, "test"))
        if ROSDEP_OF_IMPORT.get(name, name) not in deps
    ]
    assert not missing, f"{package}/package.xml: " + "; ".join(missing)
    assert "tests" not in imported_top_levels(package, "test")
    setup = (REPO / package / "setup.py").read_text()
    assert 'tests_require=["pytest"]' in setup and '"test": ["pytest"]' in setup


def test_snake_msgs_declares_every_interface_of_the_design():
    text = (REPO / "snake_msgs" / "CMakeLists.txt").read_text()
    for interface in (
        "msg/ModuleState.msg",
        "msg/ModuleStateArray.msg",
        "msg/GaitState.msg",
        "msg/BodyState.msg",
        "action/Locomote.action",
    ):
        assert f'"{interface}"' in text
        assert (REPO / "snake_msgs" / interface).is_file()
    assert "rosidl_interface_packages" in (REPO / "snake_msgs" / "package.xml").read_text()


def test_every_message_field_carries_a_comment():
    for path in (REPO / "snake_msgs").glob("*/*.*"):
        if path.suffix not in (".msg", ".action"):
            continue
        for line in path.read_text().splitlines():
            stripped = line.strip()
            if stripped and not stripped.startswith("#") and stripped != "---":
                assert "#" in stripped, f"{path.name}: field without a comment: {stripped}"


def test_status_bits_are_distinct_powers_of_two():
    from snake_msgs.msg import ModuleState

    bits = {k: v for k, v in vars(ModuleState).items() if k.startswith("STATUS_")}
    assert len(bits) >= 8
    assert all(v > 0 and v & (v - 1) == 0 for v in bits.values()), bits
    assert len(set(bits.values())) == len(bits)


def test_setup_sh_from_bash_gives_rclpy_messages_and_the_venv_prefix():
    out = sourced(
        'python -c "import rclpy, snake_msgs.msg, snake_msgs.action; print(rclpy.__file__)"'
        ' && echo "AMENT=$AMENT_PREFIX_PATH" && echo "RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE"'
    )
    assert str(REPO / ".venv") in out.splitlines()[0]
    ament = re.search(r"^AMENT=(.*)$", out, re.M).group(1).split(":")
    assert str(REPO / ".venv") in ament
    assert str(REPO / "ros2_ws" / "install" / "snake_msgs") in ament
    assert "RANGE=LOCALHOST" in out


def test_setup_sh_works_from_plain_sh_and_keeps_a_callers_discovery_range():
    out = sourced(
        'python -c "import snake_msgs.msg" && echo "RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE"',
        shell="sh",
        env={"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"},
    )
    assert "RANGE=SUBNET" in out


def test_every_executable_is_on_path_by_its_ros2_run_name():
    names = [name for package in PYTHON_PACKAGES for name in console_scripts(package)]
    assert names, "no executables declared"
    out = sourced(" && ".join(f"command -v {name}" for name in names))
    for name, line in zip(names, out.splitlines(), strict=True):
        assert line.endswith("/" + name)
        package = next(p for p in PYTHON_PACKAGES if name in console_scripts(p))
        if not name.startswith("snake-"):
            assert f"/install/{package}/lib/{package}/" in line, line


def test_no_placeholder_executables_and_every_design_node_exists():
    for package, executables in NODE_EXECUTABLES.items():
        scripts = console_scripts(package)
        for name in executables:
            assert name in scripts, f"{package} lacks the executable {name}"
            module, function = lazy_target(*scripts[name].split(":"))
            source = REPO / package / (module.replace(".", "/") + ".py")
            tree = ast.parse(source.read_text())
            assert any(isinstance(n, ast.FunctionDef) and n.name == function for n in tree.body), (
                f"{scripts[name]} -> {module}:{function} does not exist"
            )


def lazy_target(module: str, name: str) -> tuple[str, str]:
    """The "module:function" an entry_points.py name hands over to (snake_common.entry)."""
    package = module.split(".")[0]
    tree = ast.parse((REPO / package / (module.replace(".", "/") + ".py")).read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and node.targets[0].id == name:
            call = node.value
            assert isinstance(call, ast.Call) and call.func.id == "lazy_main", ast.dump(call)
            target_module, _, function = call.args[0].value.partition(":")
            return target_module, function
    return module, name


def test_second_build_has_nothing_to_do():
    # `make -q` exits 0 only when every target is up to date: the build that ran
    # before this test left nothing for a second `make build` to redo.
    result = subprocess.run(["make", "-q", "build"], cwd=REPO, capture_output=True, text=True)
    assert result.returncode == 0, "make build would rebuild: " + result.stdout + result.stderr


def test_python_picker_names_what_is_missing():
    result = subprocess.run(
        ["/bin/sh", str(REPO / "tools" / "pick_python.sh")],
        env={"PATH": "/nonexistent"},
        capture_output=True,
        text=True,
    )
    assert result.returncode != 0
    assert "CPython 3.10-3.13" in result.stderr


def test_robot_yaml_agrees_with_the_parameter_table():
    from snake_common.params import SHARED

    data = yaml.safe_load((REPO / "snake_common" / "config" / "robot.yaml").read_text())
    flat = {}

    def walk(prefix, node):
        for key, value in node.items():
            name = f"{prefix}.{key}" if prefix else key
            if isinstance(value, dict):
                walk(name, value)
            else:
                flat[name] = value

    walk("", data["/**"]["ros__parameters"])
    assert set(flat) == {s.name for s in SHARED}
    for spec in SHARED:
        value = flat[spec.name]
        if isinstance(spec.default, float) and math.isnan(spec.default):
            assert math.isnan(value), spec.name
        else:
            assert value == spec.default, spec.name


def test_ruff_finds_nothing():
    check = subprocess.run(
        [str(VENV_BIN / "ruff"), "check", "."], cwd=REPO, capture_output=True, text=True
    )
    assert check.returncode == 0, check.stdout + check.stderr
    fmt = subprocess.run(
        [str(VENV_BIN / "ruff"), "format", "--check", "."],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert fmt.returncode == 0, fmt.stdout + fmt.stderr


def test_dockerfile_is_clean_for_hadolint():
    result = subprocess.run(
        [str(VENV_BIN / "hadolint"), str(REPO / "docker" / "Dockerfile")],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_image_builds_the_same_packages_as_the_venv():
    text = (REPO / "docker" / "Dockerfile").read_text()
    assert re.search(r"^FROM ros:jazzy-ros-base\b", text, re.M)
    copied = set(re.findall(r"^COPY (snake_\w+) src/\1$", text, re.M))
    manifests = set(re.findall(r"^COPY (snake_\w+)/package.xml src/\1/package.xml$", text, re.M))
    assert copied == set(PACKAGES), "Dockerfile builds other packages than the venv"
    assert manifests == set(PACKAGES), "rosdep must see every package.xml"
    assert "rosdep install --from-paths src" in text
    assert "colcon build" in text
    entrypoint = (REPO / "docker" / "entrypoint.sh").read_text()
    assert "/opt/ros/" in entrypoint and "/opt/snake/setup.bash" in entrypoint


def test_custom_rosdep_keys_cover_what_rosdistro_lacks():
    custom = yaml.safe_load((REPO / "docker" / "rosdep.yaml").read_text())
    used = set().union(*(declared_test_dependencies(p) for p in PACKAGES))
    assert "python3-mcap" in custom
    assert set(custom) <= used, "custom keys nobody uses"


# compose services that run something other than one of our nodes
OTHER_SERVICES = {"foxglove_bridge", "cli"}


def test_compose_has_a_service_per_node_and_the_two_profiles():
    compose = yaml.safe_load((REPO / "docker" / "compose.yaml").read_text())
    services = compose["services"]
    declared = {
        name for package in PYTHON_PACKAGES for name in console_scripts(package)
    }  # every command must name a real executable
    for name, service in services.items():
        assert service["network_mode"] == "host", name
        assert service["environment"]["ROS_DOMAIN_ID"].startswith("${ROS_DOMAIN_ID"), name
        command = service["command"]
        if name in OTHER_SERVICES:
            continue
        assert command[:2] == ["ros2", "run"], name
        assert command[3] in declared, f"{name}: {command[3]} is not an executable"
    nodes = {"gait_planner", "kinematic_sim", "bus_driver", "recorder", "player"}
    assert nodes <= set(services)
    assert "sim" in services["kinematic_sim"]["profiles"]
    assert "robot" in services["bus_driver"]["profiles"]
    assert "sim" not in services["bus_driver"]["profiles"]
    assert "robot" not in services["kinematic_sim"]["profiles"]
    assert {"sim", "robot"} <= set(services["gait_planner"]["profiles"])
    driver = services["bus_driver"]
    assert "/dev:/dev" in driver["volumes"], "replugged adapters must stay visible"
    assert "c 188:* rmw" in driver["device_cgroup_rules"]
    assert any(arg.startswith("driver.port:=${SNAKE_BUS_DEVICE") for arg in driver["command"])


def test_compose_runs_the_ros2_cli_on_the_callers_graph():
    """`docker compose -f docker/compose.yaml run --rm cli ros2 topic list` from a laptop shell
    reaches the laptop's graph: host network, the caller's domain and discovery range (the
    laptop default LOCALHOST, as ros2_ws/setup.sh), an image with ros2 and snake_msgs."""
    compose = yaml.safe_load((REPO / "docker" / "compose.yaml").read_text())
    cli = compose["services"]["cli"]
    assert cli["network_mode"] == "host"
    env = cli["environment"]
    assert env["ROS_DOMAIN_ID"] == "${ROS_DOMAIN_ID:-0}"
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
    assert cli["profiles"] == ["cli"], "no `up` starts it, `run` does"
    assert cli["restart"] == "no"
    # the stack's image: FROM ros:jazzy-ros-base (ros2cli) with snake_msgs built in, so that
    # `ros2 topic echo /snake/gait_state` and `ros2 action send_goal /snake/locomote` work
    assert cli["image"] == compose["services"]["gait_planner"]["image"]
    entrypoint = (REPO / "docker" / "entrypoint.sh").read_text()
    assert "/opt/ros/" in entrypoint and 'exec "$@"' in entrypoint


def test_compose_runs_foxglove_bridge_on_the_robot_pc():
    compose = yaml.safe_load((REPO / "docker" / "compose.yaml").read_text())
    bridge = compose["services"]["foxglove_bridge"]
    assert bridge["command"][:4] == ["ros2", "run", "foxglove_bridge", "foxglove_bridge"]
    assert any(arg.startswith("port:=${FOXGLOVE_PORT:-8765}") for arg in bridge["command"])
    assert bridge["profiles"] == ["view"]
    # rosdep installs it in the image: some manifest the Dockerfile copies depends on it
    assert any("foxglove_bridge" in dependencies(p) for p in PACKAGES)


def test_ci_runs_make_test_and_nothing_else():
    lines = [
        line.strip()
        for line in (REPO / ".ci" / "run").read_text().splitlines()
        if line.strip() and not line.startswith("#")
    ]
    assert lines[-1] == "make test"
    assert all(line.startswith(("set ", "cd ")) for line in lines[:-1])
