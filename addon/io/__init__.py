"""The side that never imports bpy (numpy, OpenImageIO, matplotlib): one frame through the core
(frame), the image errors and jitter measures (metrics), per-frame records and their merge
(animation), image files, the sample-class overlay, plots and the material mapping rules. Tools and
tests run it without Blender."""
