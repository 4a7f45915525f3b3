#!/usr/bin/env python3
"""Build dist/HypoidGearPair.fmu (see fmu_src/build.py)."""
import sys

from fmu_src.build import main

if __name__ == "__main__":
    sys.exit(main())
