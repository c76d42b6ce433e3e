"""Recording: channels at fs plus the metadata that made them; conversion to the row schema."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from faultgen.io import schema
from faultgen.physics.scenario import Scenario


@dataclass
class Recording:
    """Signal channels (name -> float array at ``fs``) and flat metadata (SI values)."""

    channels: dict
    fs: float
    meta: dict = field(default_factory=dict)

    @property
    def n_samples(self) -> int:
        return len(next(iter(self.channels.values())))

    @property
    def duration(self) -> float:
        return self.n_samples / self.fs

    def to_row(self) -> dict:
        row = dict(self.meta)
        row.update({"fs": float(self.fs), "duration": self.duration, "schema_version": schema.SCHEMA_VERSION})
        for name, x in self.channels.items():
            row[name] = np.asarray(x, dtype=np.float32)
        return row


def scenario_metadata(sc: Scenario, recording_id: str | None = None) -> dict:
    """Metadata columns of a simulated row: the scenario resolved to concrete values."""
    b = sc.test_bearing()
    d = sc.to_dict()
    d.update({
        "recording_id": recording_id or f"sim-{sc.seed}",
        "source": "faultgen",
        "label": sc.label,
        "bearing": b.name,
        "n_balls": b.n_balls,
        "ball_diameter": b.ball_diameter,
        "pitch_diameter": b.pitch_diameter,
        "contact_angle": b.contact_angle,
        "clearance": b.clearance,
        "hertz_kb": b.load_deflection_constant,
    })
    from faultgen.physics.rig import get_rig

    rig = get_rig(sc.rig, disk_positions=sc.disk_positions, shaft_density=sc.shaft_density)
    d["shaft_density"] = rig.shaft.density
    d["shaft_mass"] = rig.shaft.mass
    for k, v in b.frequencies(sc.rpm).items():
        d[f"{k}_hz"] = v
    d["snr_db"] = float("nan") if sc.snr_db is None else float(sc.snr_db)
    return d
