"""python -m analysis EXPORT --out DIR [--margin 0.05] [--margin-note TEXT] [--alpha 0.05]
[--keep-unfetched] [--include-incomplete] [--max-stall-ms N] [--max-hidden-ms N] [--max-side-share S]
[--min-median-response-ms N] [--keep-uninformative] [--pool-systems]; EXPORT: the export's folder or its
responses.csv."""
import argparse
import sys

from .data import AnalysisError
from .run import add_exclusion_options, rules, run, summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m analysis",
                                     description="Tests both hypotheses on a study's export.")
    parser.add_argument("responses", metavar="EXPORT",
                        help="the export's folder (responses.csv, participants.csv, study.json) or its responses.csv")
    parser.add_argument("--out", required=True, help="folder for report.html, report.md, results.json, figures")
    parser.add_argument("--margin", type=float, default=None,
                        help="equivalence margin around 0.5 (default: study.json's equivalence_margin, else 0.05)")
    parser.add_argument("--margin-note", default=None,
                        help="why the margin was chosen (default: study.json's margin_justification)")
    parser.add_argument("--alpha", type=float, default=None, help="significance level (default 0.05)")
    parser.add_argument("--participants", default=None,
                        help="participants.csv for the participant flow (default: the one beside the responses)")
    parser.add_argument("--study", default=None, help="the study's settings file (default: study.json beside them)")
    add_exclusion_options(parser)
    args = parser.parse_args(argv)
    # Decision sentences use ±, α and dashes: never let a C or Latin-1 locale turn them into a crash.
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure:
            reconfigure(errors="backslashreplace")
    try:
        results = run(args.responses, args.out, args.margin, args.alpha, args.margin_note, args.participants,
                      args.study, rules(args), args.pool_systems)
    except AnalysisError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print("\n".join(summary(results, args.out)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
