#!/usr/bin/env python3
"""Writes sessions/expert.trajectory.json: a scripted expert performance of a stapled side-to-side
anastomosis on the default scene (sessions/side_to_side.json), as keyframes (schemas/trajectory.schema.json).

Standard library only. Run from anywhere:  python3 sessions/make_expert.py
Perturbed performances for tests of the scoring (tests/scoring/): --out FILE, --fire-after-lock S
(press the fire button S seconds after the lever closed instead of the 15 s compression) and
--tip-depth-mm D (insert both forks only this deep), --anvil-tip-depth-mm D (the anvil only).

Scene facts it relies on (world frame, mm): limbs along +x from the open ends (layer 0) at x = 0 to
x = 120; A centred at y = +17, B at y = -17, radius 15; 20 layers, 6.32 mm apart. The limbs keep
their lumen (shear links, hinge bending, tissue contact: issue 12) but sag on the table under their
weight: after 1 s the open ends (layer 0) are ovals about 38 mm wide and 18 mm high (particle centres
from z = 2.5 to 20), mid-length rings 34 x 24 mm; the antimesenteric borders (A: j = 15, B: j = 5)
face each other near y = +-1.4 at z = 11 (layer 0) to 14 (layer 10). Tool frames (sim/tool_geometry.hpp): origin = forceps jaw hinge / fork
heel, local +x towards the tip; identity orientation = pointing along +x, up = +z. Forks are 60 mm
long, 6 mm wide, 4 mm thick.

The performance (62 s):
   0 -  1 s  nothing moves (the limbs settle on the table)
   1 - 15 s  forceps: to the open end of limb A, grasps its rim (top of layer 0) between open jaws,
             closes, lifts it 2 mm, lowers it, opens (release), backs out along -x and goes away
  14 - 24 s  anvil: to the entry line in front of A's open end, 12.5 mm high (in the lumen, just
             above the antimesenteric particle of layer 0) and 5.6 mm inside A's antimesenteric wall
             (y = 7), then in along +x
             to a tip depth of 52 mm (heel at x = -8): 9 layers covered
  19 - 29 s  cartridge: the same into limb B (y = -7)
  29 - 31 s  both forks brought together (y = +-6; parallel, heels aligned)
  31.5-33 s  cartridge lever closed (jaw 1 -> 0): the stapler locks near 33 s
  48.0-48.1  fire button (bit 0 on the cartridge) pressed for 0.1 s, after 15 s of compression with
             the stapler closed (precompression before firing: Nakayama et al., Surg Endosc 2011;
             Chekan & Whelan, Med Devices 2014)
  50 - 51 s  lever opened (unlocks)
  52 - 58.5  forks apart again and withdrawn along -x; the cut lies on both antimesenteric borders
             (j_c + 1/2 within the half-link floor of A: j = 15 and B: j = 5)
  58.5-62 s  tools back to their start poses
"""
import argparse
import json
import os

ENTRY_X = -70.0     # heel x in front of the open ends
HEEL_IN = -8.0      # heel x when inserted: tip at 52 mm
Z_FORK = 12.5       # fork centre height: the cutting plane (horizontal through both forks) crosses
                    # layer 0 between particles 14 and 15 of A (5 and 6 of B)
Y_IN, Y_CLOSED = 7.0, 6.0
END_T = 62.0        # session end
FIRE_T = 48.0       # fire button pressed: 15 s after the lock (near 33 s)


def kf(t, pos, jaw=None, buttons=None):
    k = {"t_s": round(t, 6), "position_mm": [round(c, 4) for c in pos]}
    if jaw is not None:
        k["jaw"] = jaw
    if buttons:
        k["buttons"] = buttons
    return k


def forceps():
    rim = (0.0, 17.0, 20.7)             # top of A's layer 0 (the sagging open end's upper wall)
    # The rim sits 9 mm along the 20 mm jaws, on their centre line, so layer 1 (6.3 mm further in)
    # is between the jaws too: with the rim 14 mm along, layer 1 lay at the jaw tips, rode up over
    # the closing upper jaw and pulled the rim out of the grasp.
    hinge = (rim[0] - 9.0, rim[1], rim[2])
    start = (-60.0, 0.0, 80.0)
    return [
        kf(0.0, start, jaw=1.0),
        kf(1.0, start),
        kf(2.5, (-40.0, 17.0, 30.0)),
        kf(4.0, (-35.0, 17.0, 20.7)),
        kf(6.0, hinge),
        kf(6.5, hinge),
        kf(7.0, hinge, jaw=0.0),                                  # close: grasp below jaw 0.2
        kf(7.5, hinge),
        kf(9.0, (hinge[0], hinge[1], hinge[2] + 2.0)),            # lift the rim 2 mm (a higher lift
        kf(10.0, (hinge[0], hinge[1], hinge[2] + 2.0)),           # rolls limb A's ring off its border)
        kf(11.5, (hinge[0], hinge[1], hinge[2] + 1.0)),           # lower it back
        kf(12.0, (hinge[0], hinge[1], hinge[2] + 1.0), jaw=1.0),  # open: release above 0.5
        kf(13.0, (-35.0, 17.0, 21.7)),                            # back out along -x, jaws open
        kf(15.0, (-60.0, 40.0, 80.0)),
        kf(END_T, (-60.0, 40.0, 80.0)),
    ]


def fork(sign, t_go, heel_in=HEEL_IN):
    """sign +1: anvil into A, -1: cartridge into B. t_go: when it leaves its start pose."""
    start = (-100.0, 17.0 * sign, 17.0)
    entry = (ENTRY_X, Y_IN * sign, Z_FORK)
    inside = (heel_in, Y_IN * sign, Z_FORK)
    closed = (heel_in, Y_CLOSED * sign, Z_FORK)
    keys = [
        kf(0.0, start, jaw=1.0),
        kf(t_go, start),
        kf(t_go + 3.0, entry),
        kf(t_go + 4.0, entry),
        kf(t_go + 10.0, inside),   # 62 mm at about 10 mm/s
    ]
    if sign > 0:  # the anvil waits for the cartridge, then both close in
        keys += [kf(29.0, inside), kf(31.0, closed), kf(FIRE_T + 3.9, closed)]
    else:
        keys += [
            kf(31.0, closed),
            kf(31.5, closed),
            kf(33.0, closed, jaw=0.0),            # closing lever: locks below 0.1
            kf(FIRE_T, closed, buttons=1),        # fire after the compression time, held 0.1 s
            kf(FIRE_T + 0.1, closed),
            kf(FIRE_T + 2.0, closed),
            kf(FIRE_T + 3.0, closed, jaw=1.0),    # open: unlocks above 0.2
            kf(FIRE_T + 3.9, closed),
        ]
    keys += [
        kf(FIRE_T + 4.0, inside),
        kf(FIRE_T + 10.5, entry),
        kf(FIRE_T + 13.0, start),
        kf(END_T, start),
    ]
    return keys


def main():
    global FIRE_T
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", help="output file (default sessions/expert.trajectory.json)")
    ap.add_argument("--fire-after-lock", type=float, help="fire this many seconds after the lever closed (33 s)")
    ap.add_argument("--tip-depth-mm", type=float, help="tip depth of both forks (default 52 mm)")
    ap.add_argument("--anvil-tip-depth-mm", type=float,
                    help="tip depth of the anvil only (heels more than 5 mm apart do not lock)")
    args = ap.parse_args()
    if args.fire_after_lock is not None:
        FIRE_T = 33.0 + args.fire_after_lock
    heel = HEEL_IN if args.tip_depth_mm is None else args.tip_depth_mm - 60.0
    anvil_heel = heel if args.anvil_tip_depth_mm is None else args.anvil_tip_depth_mm - 60.0
    doc = {
        "staplesim_trajectory": 1,
        "scene": "side_to_side",
        "description": "Scripted expert side-to-side stapled anastomosis (see sessions/make_expert.py for the plan).",
        "generator": "sessions/make_expert.py",
        "tools": {
            "forceps": {"keyframes": forceps()},
            "anvil": {"keyframes": fork(+1, 14.0, anvil_heel)},
            "cartridge": {"keyframes": fork(-1, 19.0, heel)},
        },
    }
    # One keyframe per line: readable diffs.
    lines = ["{"]
    head = [k for k in doc if k != "tools"]
    for k in head:
        lines.append(f"  {json.dumps(k)}: {json.dumps(doc[k])},")
    lines.append('  "tools": {')
    names = list(doc["tools"])
    for n, name in enumerate(names):
        lines.append(f'    {json.dumps(name)}: {{"keyframes": [')
        keys = doc["tools"][name]["keyframes"]
        for i, key in enumerate(keys):
            lines.append("      " + json.dumps(key) + ("," if i + 1 < len(keys) else ""))
        lines.append("    ]}" + ("," if n + 1 < len(names) else ""))
    lines.append("  }")
    lines.append("}")
    out = args.out or os.path.join(os.path.dirname(os.path.abspath(__file__)), "expert.trajectory.json")
    with open(out, "w") as f:
        f.write("\n".join(lines) + "\n")
    json.load(open(out))  # it parses


if __name__ == "__main__":
    main()
