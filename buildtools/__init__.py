"""What `python3 build.py` does, one module per job. Standard library only, Python 3.9 or later:
build.py imports this before any virtual environment exists.

    common       paths, logging, running commands, SetupError
    environment  system packages (by command), Pythons, the two virtual environments
    native       the core: zig toolchain, wheels, auditwheel, the copy Debian's Blender loads
    packaging    the Blender extension's zip
    testing      the test runs, the sanitizer build, the lizard report
    daemons      which daemons a run started, so that it stops exactly those
    cluster      the one-node SLURM cluster
    runs         demo, docs and bench
    mutants      the mutation run (`build.py mutants`)
"""
