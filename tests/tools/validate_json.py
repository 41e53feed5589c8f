#!/usr/bin/env python3
"""Validates JSON files against a JSON Schema (draft 7) with the `jsonschema` package.

usage: validate_json.py SCHEMA FILE...   prints one line per file: "ok FILE" or "invalid FILE: PATH: MESSAGE"
Exit 0 when it could check every file (whatever the verdicts), 2 when the validator itself failed.
"""
import json
import sys

try:
    import jsonschema
except ImportError:
    print("error: python3-jsonschema is not installed", file=sys.stderr)
    sys.exit(2)

schema = json.load(open(sys.argv[1]))
jsonschema.Draft7Validator.check_schema(schema)
validator = jsonschema.Draft7Validator(schema)
for path in sys.argv[2:]:
    try:
        doc = json.load(open(path))
    except ValueError as e:
        print(f"invalid {path}: /: not JSON: {e}")
        continue
    errors = sorted(validator.iter_errors(doc), key=lambda e: list(e.absolute_path))
    if not errors:
        print(f"ok {path}")
    else:
        e = errors[0]
        where = "/" + "/".join(str(p) for p in e.absolute_path)
        print(f"invalid {path}: {where}: {e.message}")
