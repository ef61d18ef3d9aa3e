"""awd_sim: ament_python package (``colcon build``; ``ros2 run awd_sim <node>``) and plain pip package.

Installs the node executables into ``lib/awd_sim`` (setup.cfg), and into ``share/awd_sim``: the
package.xml, the ament resource marker, msg_conventions/, params/ and the launch file
(awd_sim.conventions.data_dir looks there when the source tree is not next to the package).
"""

from pathlib import Path

from setuptools import find_packages, setup

NAME = "awd_sim"
ROOT = Path(__file__).resolve().parent
NODES = ("driver", "powertrain", "awd_module", "awd_controller", "chassis", "recorder")
VIEWERS = ("live_view",)  # started by `awd-sim run --foxglove`, not by the launch file


def tree(folder: str) -> list[tuple[str, list[str]]]:
    """(share/awd_sim/<dir>, [files]) for every directory below ``folder`` with files (relative paths)."""
    out = []
    for d in sorted(p for p in (ROOT / folder).rglob("*") if p.is_dir()) + [ROOT / folder]:
        data = (".yaml", ".csv", ".dbc")
        files = sorted(str(f.relative_to(ROOT)) for f in d.iterdir() if f.is_file() and f.suffix in data)
        if files:
            out.append((f"share/{NAME}/{d.relative_to(ROOT)}", files))
    return out


setup(
    name=NAME,
    version="0.1.0",
    packages=find_packages(include=[NAME, f"{NAME}.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{NAME}"]),
        (f"share/{NAME}", ["package.xml"]),
        (f"share/{NAME}/launch", ["launch/awd_sim.launch.py", "launch/foxglove_layout.json"]),
        *tree("msg_conventions"),
        *tree("params"),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="awd_sim maintainers",
    maintainer_email="awd-sim@example.com",
    description="Simulation environment for all-wheel-drive vehicles (ROS 2 node graph + validation workbench)",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            *(f"{node} = {NAME}.nodes.{node}:main" for node in (*NODES, *VIEWERS)),
            f"awd-sim = {NAME}.cli:main",
        ]
    },
)
