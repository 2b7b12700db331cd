"""The scenes and what is measured on them (none of it ships in the extension): the .blend files and
make_scenes.py that builds them, the plain-numpy scene builders (procedural, paper_scenes,
newell_teapot), and the scripts behind the README's tables (figures, paper_table, goals,
certify_table, jitter_table)."""
