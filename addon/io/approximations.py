"""Approximations of Blender features, as plain records (no bpy).

Extraction makes one list of them per export; the render window, the Rendered viewport's overlay,
the Scene Check panel and the batch tool's stderr and stats.json all show that same list.
"""

from __future__ import annotations

import threading
from dataclasses import asdict, dataclass

# What an approximation is about: the word that starts its line.
SUBJECTS = ("scene", "object", "material", "light", "image", "world")


@dataclass(frozen=True)
class Approximation:
    subject: str      # one of SUBJECTS
    name: str         # the object's, material's, light's or image's name ("" for the scene)
    message: str      # what Blender does that this render does not, and what it does instead
    node: str = ""    # the shader node concerned, if any

    def text(self) -> str:
        where = self.subject.capitalize() + (f" '{self.name}'" if self.name else "")
        if self.node:
            where += f", node '{self.node}'"
        return f"{where}: {self.message}"

    def as_dict(self) -> dict:
        return asdict(self)

    @staticmethod
    def from_dict(data: dict) -> "Approximation":
        return Approximation(str(data["subject"]), str(data["name"]), str(data["message"]), str(data.get("node", "")))


class ApproximationList(list):
    """Approximations in the order found, each once."""

    def add(self, subject: str, name: str, message: str, node: str = "") -> None:
        record = Approximation(subject, name, message, node)
        if record not in self:
            self.append(record)

    def extend_unique(self, records) -> None:
        for record in records:
            if record not in self:
                self.append(record)


def summary_line(approximations) -> str:
    """The stats line's short part: how many there are, and where the list is."""
    count = len(approximations)
    if count == 0:
        return ""
    return f"{count} approximation{'s' if count != 1 else ''} (Render Properties > Scene Check)"


def merged(record_lists) -> list:
    """The approximations of several frames as dicts, each once, in first-seen order (for stats.json)."""
    seen, out = set(), []
    for records in record_lists:
        for data in records or ():
            key = (data["subject"], data["name"], data.get("node", ""), data["message"])
            if key not in seen:
                seen.add(key)
                out.append(dict(data))
    return out


class LatestApproximations:
    """The newest export's approximations per scene, for the Scene Check panel to draw. Renders export on
    a job thread and the viewport on the main thread, so it is guarded by a lock (plain Python data,
    never Blender data)."""

    def __init__(self):
        self._lock = threading.Lock()
        self._by_scene = {}

    def set(self, scene_name: str, records, source: str) -> None:
        with self._lock:
            self._by_scene[scene_name] = (list(records), source)

    def get(self, scene_name: str):
        """(records, source) or None; source says which export made them ("F12 render, frame 3", ...)."""
        with self._lock:
            return self._by_scene.get(scene_name)

    def clear(self) -> None:
        with self._lock:
            self._by_scene.clear()


LATEST = LatestApproximations()
