from glob import glob

from setuptools import find_packages, setup

PACKAGE = "snake_common"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", glob("config/*.yaml") + glob("config/*.xml")),
    ],
    install_requires=["setuptools"],
    # colcon test runs test/ with pytest when it is a declared test dependency.
    tests_require=["pytest"],
    extras_require={"test": ["pytest"]},
    zip_safe=True,
    maintainer="Snake stack maintainers",
    maintainer_email="snake-stack@example.org",
    description="Shared robot parameters, joint naming and the rclpy parameter helpers every snake node uses.",
    license="Apache-2.0",
    entry_points={"console_scripts": []},
)
