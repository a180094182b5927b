"""Motion-capture file players (C3D, BVH) for the device bridge.

In lockstep a player gives one frame per tick (tick t → frame t, the last frame
held at the end of the file); in realtime it plays at the file's own rate. With
a mapping file, frames are turned into the manikin's control points (hands,
head, pelvis, …); without one, a C3D player publishes every marker by name.
Occluded samples (NaN in the file) are never sent as numbers: they are listed
in ``occluded``.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from ardoise.bus import messages as m
from ardoise.devices.bvh import BvhClip, read_bvh
from ardoise.devices.c3d import MarkerClip, read_c3d
from ardoise.devices.mapping import Mapping, load_mapping
from ardoise.errors import SpecError
from ardoise.spec.launch import DeviceEntry


class MocapPlayer:
    def __init__(self, clip: MarkerClip | BvhClip, mapping: Mapping | None = None) -> None:
        if mapping is None and not isinstance(clip, MarkerClip):
            raise SpecError(f"{clip.source}: a BVH device needs a mapping file (its positions are in file units; the mapping's scale makes them metres)")
        if mapping is not None:
            mapping.check(clip)
        self.clip, self.mapping = clip, mapping
        self.first_frame = getattr(clip, "first_frame", 0)

    def points(self, i: int) -> tuple[dict[str, m.MocapPoint], list[str]]:
        points: dict[str, m.MocapPoint] = {}
        occluded: list[str] = []
        if self.mapping is not None:
            for name, cp in self.mapping.control_points(self.clip, i).items():
                if cp is None:
                    occluded.append(name)
                else:
                    points[name] = m.MocapPoint(position=cp.position_m, orientation=cp.orientation)
        else:
            clip = self.clip
            assert isinstance(clip, MarkerClip)  # without a mapping, __init__ took a MarkerClip only
            frame = clip.frame(i)
            for name, p in zip(clip.names, frame):
                if np.isnan(p).any():
                    occluded.append(name)
                else:
                    points[name] = m.MocapPoint(position=(float(p[0]), float(p[1]), float(p[2])))
        return points, sorted(occluded)

    def _frame(self, device: str, seq: int, tick: int, i: int) -> m.MocapFrame:
        points, occluded = self.points(i)
        return m.MocapFrame(
            tick=tick,
            device=device,
            seq=seq,
            device_time_ns=round(i * 1e9 / self.clip.rate_hz),
            received_ns=time.monotonic_ns(),
            frame=self.first_frame + i,
            points=points,
            occluded=occluded,
        )

    def for_tick(self, device: str, tick: int, sim_time_ns: int) -> m.MocapFrame:
        return self._frame(device, tick, tick, min(tick, self.clip.frames - 1))

    def timeline(self, device: str) -> list[tuple[int, Callable[[int, int], m.MocapFrame]]]:
        return [(round(i * 1e9 / self.clip.rate_hz), lambda seq, tick, i=i: self._frame(device, seq, tick, i)) for i in range(self.clip.frames)]


def mocap_player(entry: DeviceEntry) -> MocapPlayer:
    clip = read_c3d(entry.file) if entry.kind == "c3d" else read_bvh(entry.file)
    mapping = load_mapping(entry.mapping) if entry.mapping else None
    return MocapPlayer(clip, mapping)
