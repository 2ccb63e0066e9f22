"""`fara-drake reproduce`: every table and figure of the paper, and REPORT.md
(fara_drake/reproduce/); with `--update-readme`, the README's headline table too."""

from __future__ import annotations

import logging
from pathlib import Path

from ..errors import UsageError
from ..output.results import check_output_dir, output_path
from ..runtime.progress import MessageProgress
from .inputs import drake_warnings_held, out_arg
from .options import JOBS


def add_parser(sub) -> None:
    rep = sub.add_parser(
        "reproduce", parents=[JOBS], help="every table and figure of the paper, into DIR"
    )
    rep.add_argument(
        "--out",
        help="output folder (default results/paper/, with --model "
        "results/paper-MODEL/); only what reproduce made there is "
        "ever replaced",
    )
    rep.add_argument(
        "--model",
        default="representative",
        help="representative (the default: models/README.md) | calibrated (the "
        "values identified from the paper's tables, docs/calibrate/) | "
        "PATH to a calibrated.toml of fara-drake calibrate",
    )
    rep.add_argument(
        "--quick",
        action="store_true",
        help="3 s horizon instead of 15 s, for smoke tests (the report says so)",
    )
    rep.add_argument("--no-recordings", action="store_true", help="skip the Meshcat HTML files")
    rep.add_argument(
        "--update-readme",
        metavar="README",
        help="also refresh the README's headline table and figures",
    )


def cmd_reproduce(args) -> int:
    from ..reproduce import reproduce
    from ..reproduce.readme import headline_table, update_readme

    with drake_warnings_held():
        model, out = check_reproduce(args)
    logging.getLogger("drake").setLevel(logging.WARNING)  # Meshcat's "listening on port" line
    done = reproduce(
        out,
        quick=args.quick,
        jobs=args.jobs,
        progress=MessageProgress(),
        recordings=not args.no_recordings,
        model=model,
    )
    print()
    print(headline_table(done["results"]))
    if args.update_readme:
        update_readme(args.update_readme, done)
        print(f"updated {args.update_readme}")
    print(f"\nfinished in {done['wall']:.1f} s; report: {done['report']}")
    return 0


def check_reproduce(args):
    """(the calibrated model or None, the output folder), every input checked."""
    from ..reproduce import check_reproduce_dir, load_reproduce_model
    from ..reproduce.readme import check_markers

    model = load_reproduce_model(args.model)
    out = reproduce_out(args)
    check_reproduce_dir(out)
    if args.update_readme:
        if model is not None:
            raise UsageError(
                f"--update-readme with --model {args.model}: the README's table "
                f"is the representative model's; run without --model"
            )
        text = check_writable_file(args.update_readme, "--update-readme")
        check_markers(args.update_readme, text, UsageError, "--update-readme")
    return model, out


def reproduce_out(args) -> str:
    """reproduce's folder: --out, else results/paper (the representative model) or
    results/paper-MODEL."""
    if args.out:
        return str(out_arg(args.out))
    if args.model == "representative":
        return "results/paper"
    return str(output_path("results", f"paper-{Path(args.model).stem}"))


def check_writable_file(path, field: str) -> str:
    """An existing text file that can be rewritten (a README to refresh); its text."""
    file = Path(path)
    if not file.is_file():
        raise UsageError(f"{field} {path!r}: no such file")
    try:
        text = file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise UsageError(
            f"{field} {path!r}: cannot be read as text "
            f"({getattr(err, 'strerror', None) or type(err).__name__})"
        ) from None
    check_output_dir(file.parent, field)
    return text
