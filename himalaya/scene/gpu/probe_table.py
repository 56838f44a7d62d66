"""The scene's reflection probes as one table (REFLECTION_PROBE). Pure numpy; GpuScene
uploads it when the scene has probes."""

from __future__ import annotations

import numpy as np

from himalaya.scene.gpu.layout import REFLECTION_PROBE
from himalaya.scene.probes.probe import ReflectionProbe


def probe_table(probes: tuple[ReflectionProbe, ...]) -> np.ndarray:
    table = np.zeros(len(probes), REFLECTION_PROBE)
    for row, probe in zip(table, probes, strict=True):
        row["position"][:3] = probe.position
        row["position"][3] = sum(1 << i for i, o in enumerate(probe.open_faces) if o)
        if probe.irradiance:
            row["irradiance"][:, :3] = np.asarray(probe.irradiance).reshape(9, 3)
        if probe.box is not None:
            row["box_min"][:3] = probe.box[0]
            row["box_max"][:3] = probe.box[1]
    return table
