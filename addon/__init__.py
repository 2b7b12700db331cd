"""Adaptive Sample Shading for Blender.

The modules here that do not name Blender in their docstring (procedural, overlay,
image_files, demo) use numpy only, so tools and tests run them without bpy.
"""
