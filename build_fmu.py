#!/usr/bin/env python3
"""Build dist/IsolatedStructureEquipment.fmu with pythonfmu, complete its model description and
validate it; exits non-zero on any problem. See isofmu/build.py."""

from isofmu.build import main

if __name__ == "__main__":
    main()
