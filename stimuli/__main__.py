"""python -m stimuli render-set SOURCE.csv OUT_DIR [options] | render-clip --left POSES --right POSES ... (--help)"""
import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
