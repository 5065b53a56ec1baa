"""Write the ten HSLM-A trains of EN 1991-2 Annex E as vehicle configs.

    python benchmarks/make_hslm.py      # rewrites conf/vehicle/hslm_a1.yaml ... hslm_a10.yaml

Run once; the YAML files are the product (tests/test_hslm.py checks them against an
independent construction). Geometry (EN 1991-2:2003, Annex E, Figure E.1): a leading and a
trailing power car (4 axles: 3 m, 11 m, 3 m), two end coaches, N intermediate coaches of
length D on shared (articulated) bogies of axle spacing d; every axle carries P
(Table E.1). The last power-car axle is 3.525 m from the first end-coach axle; the first
shared bogie's centre is D + 3.525/2 m behind the last power-car axle; the train is
symmetric front to back. Axle count 2 N + 14.
"""

from __future__ import annotations

from pathlib import Path

# EN 1991-2:2003 Table E.1: N intermediate coaches, coach length D [m], bogie axle
# spacing d [m], point force per axle P [kN]
HSLM_A = {
    1: (18, 18.0, 2.0, 170.0), 2: (17, 19.0, 3.5, 200.0), 3: (16, 20.0, 2.0, 180.0),
    4: (15, 21.0, 3.0, 190.0), 5: (14, 22.0, 2.0, 170.0), 6: (13, 23.0, 2.0, 180.0),
    7: (13, 24.0, 2.0, 190.0), 8: (12, 25.0, 2.5, 190.0), 9: (11, 26.0, 2.0, 210.0),
    10: (11, 27.0, 2.0, 210.0),
}
POWER_CAR = (0.0, 3.0, 14.0, 17.0)  # axle offsets within a power car [m]
CAR_GAP = 3.525  # last power-car axle to first end-coach axle [m]


def hslm_axles(n: int, coach: float, spacing: float) -> list[float]:
    """Axle offsets [m] behind the first axle of an HSLM-A train (N, D, d of Table E.1)."""
    front = list(POWER_CAR)
    end_first = front[-1] + CAR_GAP
    front += [end_first, end_first + spacing]
    first_centre = front[3] + coach + CAR_GAP / 2
    centres = [first_centre + k * coach for k in range(n + 1)]
    shared = [c + s * spacing / 2 for c in centres for s in (-1.0, 1.0)]
    # the rear half mirrors the front half about the middle of the shared bogies
    mirror = centres[0] + centres[-1]
    rear = sorted(mirror - x for x in front)
    return front + shared + rear


def main() -> None:
    root = Path(__file__).resolve().parents[1] / "vbi" / "conf" / "vehicle"
    root.mkdir(parents=True, exist_ok=True)
    for k, (n, coach, spacing, load_kn) in HSLM_A.items():
        axles = hslm_axles(n, coach, spacing)
        lines = [
            f"# HSLM-A{k}: EN 1991-2:2003 Annex E, Table E.1 (N = {n} intermediate coaches,",
            f"# D = {coach:g} m, d = {spacing:g} m, P = {load_kn:g} kN) and Figure E.1 (power cars",
            "# 3 m / 11 m / 3 m, 3.525 m to the end coach, shared bogies every D). Moving forces;",
            f"# {len(axles)} axles, {len(axles) * load_kn / 1e3:g} MN, {axles[-1]:g} m first to last axle.",
            "# Written by benchmarks/make_hslm.py; see docs/railway.md.",
            f"model: hslm_a{k}",
            "speed: 90.0                       # default speed [m/s]; swept in practice",
            "axles:                            # offsets [m] behind the first axle, loads [N]",
        ]
        lines += [f"  - {{offset: {x:.4f}, load: {load_kn * 1e3:.1f}}}" for x in axles]
        (root / f"hslm_a{k}.yaml").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
