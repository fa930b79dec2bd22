"""python -m analysis responses.csv --out DIR [--margin 0.05] [--alpha 0.05]"""
import argparse
import sys

from .data import AnalysisError, read_responses
from .report import analyse, write_report


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m analysis",
                                     description="Tests both hypotheses on an exported responses.csv.")
    parser.add_argument("responses")
    parser.add_argument("--out", required=True, help="folder for report.html, report.md, results.json, figures")
    parser.add_argument("--margin", type=float, default=0.05, help="equivalence margin around 0.5 (default 0.05)")
    parser.add_argument("--alpha", type=float, default=0.05)
    args = parser.parse_args(argv)
    if not 0 < args.margin < 0.5 or not 0 < args.alpha < 0.5:
        parser.error("--margin and --alpha must lie between 0 and 0.5")
    try:
        results = analyse(read_responses(args.responses), margin=args.margin, alpha=args.alpha)
    except AnalysisError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    out = write_report(results, args.out, source=args.responses)
    for task, sentences in results["decisions"].items():
        print(f"{task}: {sentences[0]}")
    print(f"report: {out / 'report.html'} (and report.md, results.json, rates.png, stimuli.png)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
