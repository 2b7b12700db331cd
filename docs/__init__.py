"""The documentation and the scripts that regenerate its measured parts (update_readme.py,
screenshots.py)."""
