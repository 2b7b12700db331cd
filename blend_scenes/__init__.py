"""The scenes and what is measured on them (none of it ships in the extension): the .blend files and
make_scenes.py that builds them, the plain-numpy scene builders (procedural, paper_scenes,
newell_teapot), and the scripts behind the README's tables (figures, paper_table, goals,
certify_table, jitter_table), and cost_2d_table (2D against 1D certified cost, #33)."""
