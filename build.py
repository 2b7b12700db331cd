#!/usr/bin/env python3
"""The project's one entry point.

    python3 build.py setup   virtual environments (.venv: bpy 5.3 on Python 3.13; .venv311: bpy 5.0.1
                             on Python 3.11) with pinned packages, and every system package the project uses
    python3 build.py build   the native core as a wheel for each of those Pythons, installed into it
    python3 build.py test    setup and build where needed, then every test, then lizard's report
                             (--long: 10,000 cases a property test; --sanitize: the core tests on an
                             ASan and UBSan build of the core); stops the daemons the tests started
    python3 build.py demo    setup and build where needed, then render the built-in four-light sphere
    python3 build.py package setup and build where needed, then write the Blender extension's zip
                             (the add-on with the core's wheels) into dist/
    python3 build.py bench   setup and build where needed, then run bench/ and write bench/results.md,
                             bench/results.json and bench/results.png
    python3 build.py docs    setup and build where needed, then regenerate the measured tables in
                             README.md and docs/, and docs/scenes/*.png (the benchmark's from its last results)
    python3 build.py cluster setup where needed, then start a one-node SLURM cluster on localhost
                             (munge, slurmctld, slurmd; state in build/cluster/) unless it is up
                             (--stop: shut it down)
    python3 build.py mutants one-line mutants of the core against tests/core, and mutmut over
                             addon/io: the score and every survivor (minutes; not part of CI)

Each command installs only the system packages it needs. Every step is idempotent: a second run
checks hashes and does nothing that is already done. Runs with any Python 3.9 or later; it imports
only buildtools/ (one module per job, standard library only), never the project's own modules.
"""

from __future__ import annotations

import argparse
import sys

from buildtools import cluster, environment, native, packaging, runs, testing
from buildtools.common import SetupError


def parse(argv):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("setup", help="create the virtual environments and install what the project needs")
    sub.add_parser("build", help="build and install the native core (incremental)")
    t = sub.add_parser("test", help="set up, build and run every test; extra arguments go to pytest")
    t.add_argument("--long", action="store_true", help="10,000 cases for each property test")
    t.add_argument("--sanitize", action="store_true",
                   help="build the core with ASan and UBSan and run the core tests on it instead")
    t.add_argument("pytest_args", nargs=argparse.REMAINDER)
    sub.add_parser("demo", help="render the built-in four-light sphere into out/demo")
    sub.add_parser("package", help="write the Blender extension zip into dist/")
    b = sub.add_parser("bench", help="run the benchmarks into bench/results.md; extra arguments go to bench/run.py")
    b.add_argument("bench_args", nargs=argparse.REMAINDER)
    c = sub.add_parser("cluster", help="start a one-node SLURM cluster on localhost (build/cluster/)")
    c.add_argument("--stop", action="store_true", help="shut the cluster down")
    d = sub.add_parser("docs", help="regenerate every measured table and figure (docs/update_readme.py)")
    d.add_argument("names", nargs="*", help="only these blocks (scenes, pipe, paper, goals, certify, jitter, bench)")
    m = sub.add_parser("mutants", help="the mutation run: core mutants against tests/core, mutmut over addon/io")
    m.add_argument("--only", nargs="*", default=None, help="only the core mutants with these names")
    m.add_argument("--skip-mutmut", action="store_true", help="only the core mutants")
    return parser.parse_args(argv)


def ready(command: str) -> None:
    """The system packages command needs, both virtual environments, and (but for cluster) the core."""
    environment.setup(command)
    if command not in ("setup", "cluster"):
        native.build()


def dispatch(args) -> int:
    if args.command == "cluster" and args.stop:
        return cluster.stop()
    ready(args.command)
    if args.command in ("setup", "build"):
        return 0
    if args.command == "test":
        return testing.sanitize_test(args.pytest_args) if args.sanitize else testing.test(args.pytest_args,
                                                                                          long=args.long)
    if args.command == "demo":
        return runs.demo()
    if args.command == "package":
        packaging.package()
        return 0
    if args.command == "bench":
        return runs.bench(args.bench_args)
    if args.command == "docs":
        return runs.docs(args.names)
    if args.command == "cluster":
        return cluster.start()
    if args.command == "mutants":
        from buildtools import mutants

        return mutants.main(only=args.only, with_mutmut=not args.skip_mutmut)
    return 0


def main(argv=None) -> int:
    args = parse(argv)
    try:
        return dispatch(args)
    except SetupError as e:
        print(f"build.py: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
