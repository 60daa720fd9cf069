"""A PlotJuggler layout (XML) with the report's curves, by topic and field path.

Open the bag in PlotJuggler, then load ``plotjuggler_layout.xml`` (File -> Load layout). Curves are
named as PlotJuggler's ROS 2 parser names message fields: ``/<topic>/<field>/<subfield>``, array
elements as ``<field>[i]``, JointState values by joint name (``/<topic>/rotor_1/velocity``).
PlotJuggler draws raw message fields: the reference the report rebuilds (hold, trajectories) and
the attitude relative to level are not among them; attitude is shown as its quaternion.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from hexrotor_bringup.reporting.session_data import (
    ALLOCATION_STATUS,
    ODOM,
    ROTOR_CMD,
    ROTOR_STATE,
    SETPOINT_POSE,
    SessionData,
)

COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf")


def _tab(parent: ET.Element, name: str, plots: list[tuple[str, list[str]]]) -> None:
    """One tab: plots stacked vertically, each (title, curve names)."""
    tab = ET.SubElement(parent, "Tab", tab_name=name, containers="1")
    container = ET.SubElement(tab, "Container")
    share = f"{1.0 / len(plots):.6f}"
    splitter = ET.SubElement(container, "DockSplitter", orientation="-", count=str(len(plots)),
                             sizes=";".join([share] * len(plots)))
    for title, curves in plots:
        area = ET.SubElement(splitter, "DockArea", name=title)
        plot = ET.SubElement(area, "plot", mode="TimeSeries", style="Lines", flip_x="false", flip_y="false")
        ET.SubElement(plot, "range", left="0", right="1", bottom="0", top="1")
        ET.SubElement(plot, "limitY")
        for k, curve in enumerate(curves):
            ET.SubElement(plot, "curve", name=curve, color=COLORS[k % len(COLORS)])


def layout_tabs(session: SessionData, rotor_field: str, rotor_count: int) -> list[tuple[str, list[tuple[str, list[str]]]]]:
    """(tab name, plots) for the topics the bag holds; ``rotor_field``: ``velocity`` or ``position``."""
    has = {name: session.topic(name) in session.topics for name in (ODOM, SETPOINT_POSE, ROTOR_CMD, ROTOR_STATE,
                                                                  ALLOCATION_STATUS)}
    odom, pose = session.topic(ODOM), session.topic(SETPOINT_POSE)
    tabs = []
    tabs.append(("position", [(f"{axis} (m)", [f"{odom}/pose/pose/position/{axis}"]
                               + ([f"{pose}/pose/position/{axis}"] if has[SETPOINT_POSE] else []))
                              for axis in "xyz"]))
    tabs.append(("attitude quaternion", [(f"q{c}", [f"{odom}/pose/pose/orientation/{c}"]
                                          + ([f"{pose}/pose/orientation/{c}"] if has[SETPOINT_POSE] else []))
                                         for c in "xyzw"]))
    tabs.append(("body rates", [(f"rate {axis} (rad/s)", [f"{odom}/twist/twist/angular/{axis}"]) for axis in "xyz"]))
    rotors = range(rotor_count)
    if has[ROTOR_CMD]:
        cmd = session.topic(ROTOR_CMD)
        tabs.append(("rotor commands", [("rotor_cmd", [f"{cmd}/values[{i}]" for i in rotors])]))
        if has[ROTOR_STATE]:
            state = session.topic(ROTOR_STATE)
            tabs.append(("rotor tracking", [(f"rotor {i + 1}", [f"{cmd}/values[{i}]",
                                                                f"{state}/rotor_{i + 1}/{rotor_field}"])
                                            for i in rotors]))
    if has[ALLOCATION_STATUS]:
        status = session.topic(ALLOCATION_STATUS)
        tabs.append(("wrench", [(f"{kind} {axis}", [f"{status}/demanded/{kind}/{axis}", f"{status}/achieved/{kind}/{axis}"])
                                for kind in ("force", "torque") for axis in "xyz"]))
        tabs.append(("allocation status", [("feasible, failsafe", [f"{status}/feasible", f"{status}/failsafe"]),
                                           ("saturated", [f"{status}/saturated[{i}]" for i in rotors])]))
    return tabs


def write_layout(path: Path, session: SessionData, rotor_field: str, rotor_count: int) -> Path:
    """Write the layout XML to ``path``."""
    root = ET.Element("root")
    widget = ET.SubElement(root, "tabbed_widget", name="Main Window", parent="main_window")
    for name, plots in layout_tabs(session, rotor_field, rotor_count):
        _tab(widget, name, plots)
    ET.SubElement(widget, "currentTabIndex", index="0")
    ET.SubElement(root, "use_relative_time_offset", enabled="1")
    tree = ET.ElementTree(root)
    ET.indent(tree, space=" ")
    tree.write(path, encoding="UTF-8", xml_declaration=True)
    return path
