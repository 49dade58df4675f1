"""Bring your own planar arm: a URDF of your own, checked, then swapped into the paper's scenario.

The arm here is written on the fly (links 1.8, 1.8, 0.6 m, heavier than the
paper's); with a file of your own, skip to ``Arm(...)``.
``python examples/other_arm.py [OUT]`` writes the URDF and a run record to OUT.
"""

import sys
from pathlib import Path

from cooppin import Arm, RunOptions, simulate

LINK = """  <link name="link{k}"><inertial><origin xyz="{c} 0 0"/><mass value="{m}"/>
    <inertia ixx="0.01" iyy="{izz}" izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="joint{k}" type="revolute"><parent link="{parent}"/><child link="link{k}"/>
    <origin xyz="{x} 0 0"/><axis xyz="0 0 1"/><limit lower="-6.3" upper="6.3" effort="500" velocity="10"/></joint>
"""


def planar_3r(lengths, masses, izz) -> str:
    """A planar 3R URDF: joint axes z, centres of mass at the link midpoints, tool frame ``ee``."""
    links, parent, x = [], "base", 0.0
    for k, (length, m, i) in enumerate(zip(lengths, masses, izz), start=1):
        links.append(LINK.format(k=k, c=length / 2, m=m, izz=i, parent=parent, x=x))
        parent, x = f"link{k}", length
    tool = f'  <link name="ee"/>\n  <joint name="tool" type="fixed"><parent link="link3"/><child link="ee"/>' \
           f'<origin xyz="{x} 0 0"/></joint>\n'
    return f'<robot name="my_3r">\n  <link name="base"/>\n{"".join(links)}{tool}</robot>\n'


out = Path(sys.argv[1] if len(sys.argv) > 1 else "examples_out")
out.mkdir(parents=True, exist_ok=True)
urdf = out / "my_3r.urdf"
urdf.write_text(planar_3r(lengths=(1.8, 1.8, 0.6), masses=(1.5, 1.2, 0.4), izz=(0.6, 0.4, 0.05)))
arm = Arm(urdf, ee_frame="ee")  # the checks cooppin applies: a non-redundant chain turning about z
print(f"{arm.name}: {arm.dof} joints {arm.joint_names}, end effector {arm.ee_frame!r}")
_, result, summary = simulate(RunOptions(case="2", controller="npid", urdf=str(urdf)), out=out / "my_3r_run")
print(f"{summary['status']}: ISE {summary['metrics']['ISE']:.3g}, record in {out / 'my_3r_run'}")
