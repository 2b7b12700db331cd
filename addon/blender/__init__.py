"""The Blender side (imports bpy): extraction gathers the evaluated depsgraph into the core's plain
arrays; properties, engine, images, operators and panels present the results; sequence renders a
frame range into a folder."""
