#!/usr/bin/env python3
"""Writes the plant variants of mjcf/hrp2_like.xml into mjcf/plants/.

The controller keeps mjcf/hrp2_like.xml as its model; these files are the
plants the robustness sweeps simulate instead (`--plant FILE`). Run from the
repository's root: python3 scripts/make-plant-variants.py
"""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SOURCE = ROOT / "mjcf" / "hrp2_like.xml"
OUT = ROOT / "mjcf" / "plants"

HEADER = "<!-- Plant variant of hrp2_like.xml, written by scripts/make-plant-variants.py: {what}. -->\n"


def scaled_masses(xml: str, factor: float) -> str:
    """Every link's mass and inertia times `factor` (centres of mass unchanged)."""
    def scale(match: re.Match) -> str:
        attrs = match.group(1)
        attrs = re.sub(r'mass="([0-9.eE+-]+)"', lambda m: f'mass="{float(m.group(1)) * factor:.6g}"', attrs)
        attrs = re.sub(r'diaginertia="([^"]+)"', lambda m: 'diaginertia="' + " ".join(f"{float(v) * factor:.6g}" for v in m.group(1).split()) + '"', attrs)
        return f"<inertial{attrs}/>"
    return re.sub(r"<inertial([^>]*)/>", scale, xml)


def with_payload(xml: str, mass: float) -> str:
    """A box of `mass` kg welded to the front of the chest, 0.15 m above its joint."""
    side = 0.12
    inertia = mass * (2 * side * side) / 12
    payload = (
        f'\n          <!-- payload: {mass} kg, a {side} m cube welded to the front of the chest -->\n'
        f'          <body name="payload" pos="0.19 0 0.15">\n'
        f'            <inertial pos="0 0 0" mass="{mass}" diaginertia="{inertia:.6g} {inertia:.6g} {inertia:.6g}"/>\n'
        f'            <geom name="payload" type="box" size="{side / 2} {side / 2} {side / 2}" rgba="0.8 0.5 0.2 1"/>\n'
        f"          </body>"
    )
    anchor = '<geom name="torso" type="box" pos="-0.02 0 0.14" size="0.13 0.17 0.16"/>'
    assert anchor in xml, "the chest's torso geom moved: update the payload anchor"
    return xml.replace(anchor, anchor + payload, 1)


def with_sole_friction(xml: str, friction: float) -> str:
    """Both sole boxes' sliding friction (they have contact priority over the floor, so theirs is used)."""
    out, count = re.subn(r'(<geom name="[rl]_sole"[^>]*friction=")([0-9.]+)', lambda m: f"{m.group(1)}{friction}", xml)
    assert count == 2, "expected the two sole geoms"
    return out


def main() -> None:
    xml = SOURCE.read_text()
    head, rest = xml.split("\n", 1)
    variants = {
        "mass_plus_10.xml": ("every link's mass and inertia +10 %", scaled_masses(rest, 1.1)),
        "mass_minus_10.xml": ("every link's mass and inertia -10 %", scaled_masses(rest, 0.9)),
        "mass_plus_20.xml": ("every link's mass and inertia +20 %", scaled_masses(rest, 1.2)),
        "mass_minus_20.xml": ("every link's mass and inertia -20 %", scaled_masses(rest, 0.8)),
        "payload_2kg.xml": ("a 2 kg payload on the front of the chest", with_payload(rest, 2.0)),
        "sole_friction_0.5.xml": ("sole friction 0.5 instead of 1.0", with_sole_friction(rest, 0.5)),
    }
    OUT.mkdir(exist_ok=True)
    for name, (what, body) in variants.items():
        (OUT / name).write_text(head + "\n" + HEADER.format(what=what) + body)
        print(f"wrote {OUT / name}: {what}")


if __name__ == "__main__":
    main()
