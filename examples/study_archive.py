"""Keep a study's results apart from its folder, and put them back (agglodem.sweeps.study_archive).

    python examples/study_archive.py save STUDY_DIR ARCHIVE
    python examples/study_archive.py restore ARCHIVE STUDY_DIR

save: copy every finished point's summary.json, config.json, run.toml and fragments.csv
(gzipped; a few kB a point, up to ~0.4 MB for a shattered one) and the study.toml into ARCHIVE.
restore: put them into STUDY_DIR (created if need be) as finished points, so that
`agglodem study --output STUDY_DIR` runs only the others and `agglodem plot STUDY_DIR` draws
them all. The full-scale steady-state map is kept this way
in docs/regime-map/archive/ while it runs, a few points a session (docs/study.md).
"""

import argparse

from agglodem.sweeps.study_archive import archive_study, restore_archive


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    save = sub.add_parser("save", help="study folder -> archive")
    save.add_argument("study_dir")
    save.add_argument("archive")
    restore = sub.add_parser("restore", help="archive -> study folder")
    restore.add_argument("archive")
    restore.add_argument("study_dir")
    args = parser.parse_args()
    if args.command == "save":
        names = archive_study(args.study_dir, args.archive)
        print(f"{len(names)} point(s) archived in {args.archive}" + (f": {', '.join(names)}" if names else ""))
    else:
        names = restore_archive(args.archive, args.study_dir)
        print(f"{len(names)} point(s) restored into {args.study_dir}" + (f": {', '.join(names)}" if names else ""))


if __name__ == "__main__":
    main()
