"""The one robot description both simulator and controller are built from.

The Franka Panda URDF (links, joints, inertias, collision meshes) comes from
the ``example-robot-data`` package at run time; no mesh is copied into this
repository. :func:`moca_arm_urdf` edits it into MOCA's arm: the gripper (hand
and fingers) is removed and the sponge tool of :class:`ToolParams` is fixed to
the flange (``panda_link8``), with a massless ``tool_tcp`` link at the centre
of the sponge's contact face. The same URDF string feeds MuJoCo
(:mod:`vicbench.robot.mujoco_model`) and Pinocchio
(:mod:`vicbench.robot.pinocchio_model`), so their models agree by
construction; a test checks they do.
"""

from __future__ import annotations

import functools
import importlib.metadata
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from vicbench.errors import ConfigError, VicbenchError
from vicbench.validation import check_range

ARM_JOINTS: tuple[str, ...] = tuple(f"panda_joint{i}" for i in range(1, 8))
"""Names of the seven arm joints, in order."""

BASE_JOINTS: tuple[str, ...] = ("base_x", "base_y", "base_yaw")
"""Names of the three base DoFs (planar omnidirectional platform)."""

FLANGE_LINK = "panda_link8"
TOOL_LINK = "sponge_tool"
TCP_LINK = "tool_tcp"
SKIN_LINK = "sponge_skin"

_PANDA_URDF_IN_DIST = "cmeel.prefix/share/example-robot-data/robots/panda_description/urdf/panda.urdf"
_REMOVED_LINKS = ("panda_hand", "panda_hand_tcp", "panda_leftfinger", "panda_rightfinger")


@dataclass(frozen=True)
class ToolParams:
    """The sponge tool fixed to the flange.

    The holder is a rigid body of ``holder_mass`` kg whose centre of mass lies
    ``holder_com`` m along the flange z axis; the sponge pad is a box of
    ``pad_size`` (x, y, z) m whose contact face lies ``length`` m from the
    flange. The pad is its own link (``sponge_skin``, ``skin_mass`` kg): in
    MuJoCo it shears against the holder on two compliant slide joints (see
    :class:`vicbench.robot.scene_params.SpongeContactParams`); in the
    controller's model it is rigid (a sponge's shear is not modelled by the
    robot's controller). Normal compliance and friction are contact properties.
    """

    holder_mass: float = 0.45
    holder_com: float = 0.05
    length: float = 0.12
    pad_size: tuple[float, float, float] = (0.10, 0.07, 0.03)
    skin_mass: float = 0.03

    def __post_init__(self) -> None:
        check_range("ToolParams.holder_mass", self.holder_mass, 1e-3, 10.0)
        check_range("ToolParams.length", self.length, 0.02, 0.5)
        check_range("ToolParams.holder_com", self.holder_com, 0.0, self.length)
        check_range("ToolParams.skin_mass", self.skin_mass, 1e-4, 1.0)
        if len(self.pad_size) != 3:
            raise ConfigError(f"ToolParams.pad_size: expected 3 values (x, y, z), got {self.pad_size!r}")
        for i, s in enumerate(self.pad_size):
            check_range(f"ToolParams.pad_size[{i}]", s, 1e-3, 0.5)
        if self.pad_size[2] >= self.length:
            raise ConfigError(
                f"ToolParams.pad_size[2]: pad thickness {self.pad_size[2]} must be below the tool length {self.length}"
            )

    @property
    def width(self) -> float:
        """Width of the cleaned strip (pad extent along y), m."""
        return self.pad_size[1]


@dataclass(frozen=True)
class BaseParams:
    """The omnidirectional platform (Robotnik SUMMIT-XL STEEL) as a rigid box.

    ``half_size`` (x, y, z) m and ``mass`` kg give its inertia (a solid box
    whose centre lies ``com_height`` m above the floor); the arm's base link
    is mounted at ``arm_mount`` (x, y, z) m in the platform frame. Both the
    MuJoCo scene and the Pinocchio model are built from these values.
    """

    mass: float = 90.0
    half_size: tuple[float, float, float] = (0.42, 0.26, 0.17)
    com_height: float = 0.25
    arm_mount: tuple[float, float, float] = (0.22, 0.0, 0.46)

    def __post_init__(self) -> None:
        check_range("BaseParams.mass", self.mass, 1.0, 1000.0)
        if len(self.half_size) != 3 or any(h <= 0 for h in self.half_size):
            raise ConfigError(f"BaseParams.half_size: expected 3 positive values, got {self.half_size!r}")
        if len(self.arm_mount) != 3:
            raise ConfigError(f"BaseParams.arm_mount: expected (x, y, z), got {self.arm_mount!r}")
        check_range("BaseParams.com_height", self.com_height, 0.0, 2.0)

    @property
    def inertia_diag(self) -> tuple[float, float, float]:
        """Principal moments of inertia about the centre of mass, kg m^2."""
        a, b, c = (2.0 * h for h in self.half_size)
        m = self.mass
        return (m * (b * b + c * c) / 12.0, m * (a * a + c * c) / 12.0, m * (a * a + b * b) / 12.0)


@functools.cache
def panda_urdf_path() -> Path:
    """Path of the Panda URDF shipped by the installed ``example-robot-data``."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:  # pragma: no cover - install error
        raise VicbenchError("example-robot-data is not installed: pip install example-robot-data") from exc
    path = Path(str(dist.locate_file(_PANDA_URDF_IN_DIST)))
    if not path.is_file():  # pragma: no cover - layout change upstream
        raise VicbenchError(f"Panda URDF not found at {path}: unsupported example-robot-data layout")
    return path


def _share_dir(urdf: Path) -> Path:
    # .../share/example-robot-data/robots/panda_description/urdf/panda.urdf -> .../share
    return urdf.parents[4]


def _fmt(*v: float) -> str:
    return " ".join(repr(float(x)) for x in v)


@functools.cache
def moca_arm_urdf(tool: ToolParams = ToolParams()) -> str:
    """Return MOCA's arm as a URDF string (Panda without gripper, with the sponge tool).

    Mesh references are made absolute (``package://`` is resolved against the
    installed example-robot-data), visual ``.dae`` meshes are dropped (MuJoCo
    does not read COLLADA; the collision STL meshes serve for rendering) and
    joint ``<dynamics>`` tags are removed (joint friction is not modelled by
    either side).
    """
    urdf = panda_urdf_path()
    share = _share_dir(urdf)
    root = ET.fromstring(urdf.read_text())
    root.set("name", "moca_arm")

    for link in list(root.findall("link")):
        if link.get("name") in _REMOVED_LINKS:
            root.remove(link)
            continue
        for visual in link.findall("visual"):
            link.remove(visual)
        for mesh in link.iter("mesh"):
            fname = mesh.get("filename", "")
            if fname.startswith("package://"):
                mesh.set("filename", str(share / fname[len("package://") :]))
    for joint in list(root.findall("joint")):
        child = joint.find("child")
        if child is not None and child.get("link") in _REMOVED_LINKS:
            root.remove(joint)
            continue
        for dyn in joint.findall("dynamics"):
            joint.remove(dyn)
    for tag in ("transmission", "gazebo"):
        for el in list(root.findall(tag)):
            root.remove(el)

    # The sponge tool: a rigid holder + pad fixed to the flange.
    sx, sy, sz = tool.pad_size
    m = tool.holder_mass
    # Inertia of a solid box of the pad's footprint and the tool's length, about its COM.
    lx, ly, lz = sx, sy, tool.length
    ixx = m * (ly**2 + lz**2) / 12.0
    iyy = m * (lx**2 + lz**2) / 12.0
    izz = m * (lx**2 + ly**2) / 12.0
    tool_link = ET.SubElement(root, "link", name=TOOL_LINK)
    inertial = ET.SubElement(tool_link, "inertial")
    ET.SubElement(inertial, "origin", xyz=_fmt(0, 0, tool.holder_com), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=repr(float(m)))
    ET.SubElement(inertial, "inertia", ixx=repr(ixx), ixy="0", ixz="0", iyy=repr(iyy), iyz="0", izz=repr(izz))
    joint = ET.SubElement(root, "joint", name="tool_mount", type="fixed")
    ET.SubElement(joint, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(joint, "parent", link=FLANGE_LINK)
    ET.SubElement(joint, "child", link=TOOL_LINK)

    skin = ET.SubElement(root, "link", name=SKIN_LINK)
    ms = tool.skin_mass
    skin_inertial = ET.SubElement(skin, "inertial")
    ET.SubElement(skin_inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(skin_inertial, "mass", value=repr(float(ms)))
    ET.SubElement(
        skin_inertial,
        "inertia",
        ixx=repr(ms * (sy**2 + sz**2) / 12.0),
        ixy="0",
        ixz="0",
        iyy=repr(ms * (sx**2 + sz**2) / 12.0),
        iyz="0",
        izz=repr(ms * (sx**2 + sy**2) / 12.0),
    )
    collision = ET.SubElement(skin, "collision", name="sponge_pad")
    ET.SubElement(collision, "origin", xyz="0 0 0", rpy="0 0 0")
    geometry = ET.SubElement(collision, "geometry")
    ET.SubElement(geometry, "box", size=_fmt(sx, sy, sz))
    skin_joint = ET.SubElement(root, "joint", name="sponge_skin_mount", type="fixed")
    ET.SubElement(skin_joint, "origin", xyz=_fmt(0, 0, tool.length - sz / 2.0), rpy="0 0 0")
    ET.SubElement(skin_joint, "parent", link=TOOL_LINK)
    ET.SubElement(skin_joint, "child", link=SKIN_LINK)

    tcp = ET.SubElement(root, "link", name=TCP_LINK)
    tcp_inertial = ET.SubElement(tcp, "inertial")
    ET.SubElement(tcp_inertial, "mass", value="0")
    ET.SubElement(tcp_inertial, "inertia", ixx="0", ixy="0", ixz="0", iyy="0", iyz="0", izz="0")
    tcp_joint = ET.SubElement(root, "joint", name="tool_tcp_joint", type="fixed")
    ET.SubElement(tcp_joint, "origin", xyz=_fmt(0, 0, tool.length), rpy="0 0 0")
    ET.SubElement(tcp_joint, "parent", link=TOOL_LINK)
    ET.SubElement(tcp_joint, "child", link=TCP_LINK)
    return ET.tostring(root, encoding="unicode")
