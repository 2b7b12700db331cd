"""One module's classes and app handlers, registered and unregistered together (uses bpy)."""

from __future__ import annotations

import bpy


def registration(classes, handlers=()):
    """(register, unregister) for `classes` (Blender's register_classes_factory: in order, then in
    reverse) and `handlers`, each (the bpy.app.handlers list's name, function): appended after the
    classes, removed before them, and only if present."""
    register_classes, unregister_classes = bpy.utils.register_classes_factory(classes)

    def register():
        register_classes()
        for name, function in handlers:
            getattr(bpy.app.handlers, name).append(function)

    def unregister():
        for name, function in handlers:
            attached = getattr(bpy.app.handlers, name)
            if function in attached:
                attached.remove(function)
        unregister_classes()

    return register, unregister
