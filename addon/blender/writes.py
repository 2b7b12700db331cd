"""Writes to Blender data from the add-on's timers and handlers (uses bpy).

Blender refuses Python writes to its data while a registered class's callback runs (a panel's
draw, a render engine's render). Up to 4.5 that refusal is one global flag, which each callback
saves and restores on whichever thread runs it: an F12 render's job thread and the UI's draws can
interleave and leave it set once the render is over (Blender bug #114455). From then on every
timer and handler write fails with "Writing to ID classes in this context is not allowed", and
every bpy.ops call with "can't modify blend data in this state", until Blender restarts.
A property's update callback always runs with writes allowed, and the window manager's own
properties can always be written, so these writes go through the update callback of one."""

from __future__ import annotations

import bpy

_requests: list = []  # [fn, args, kwargs, error] while its update callback runs


def _run_requests(_window_manager, _context) -> None:
    for request in _requests:
        fn, args, kwargs, _ = request
        try:
            fn(*args, **kwargs)
        except Exception as error:  # raised again by write_blender_data, on its caller's side
            request[3] = error


def write_blender_data(fn, *args, **kwargs) -> None:
    """Calls fn(*args, **kwargs), which writes Blender data or runs an operator, with writes allowed."""
    managers = bpy.data.window_managers
    if not managers:
        fn(*args, **kwargs)
        return
    request = [fn, args, kwargs, None]
    _requests.append(request)
    try:
        manager = managers[0]
        manager.adaptive_shading_writes = (manager.adaptive_shading_writes + 1) % 1000
    finally:
        _requests.remove(request)
    if request[3] is not None:
        raise request[3]


def register():
    bpy.types.WindowManager.adaptive_shading_writes = bpy.props.IntProperty(
        options={"HIDDEN", "SKIP_SAVE"}, update=_run_requests)


def unregister():
    del bpy.types.WindowManager.adaptive_shading_writes
