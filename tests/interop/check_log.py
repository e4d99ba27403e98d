#!/usr/bin/env python3
"""Interop check of lure logs with the official Python tools.

For each MCAP file given: read every message with the `mcap` reader, check the count against the file's
summary statistics, decode every message as JSON, validate every Foxglove-schema channel against
Foxglove's JSON schemas (--schemas, default data/schemas/foxglove) and every lure channel against the
JSON schema stored in the file. Exits non-zero on the first failure. Usage:
  pip install mcap jsonschema
  python3 tests/interop/check_log.py [--schemas DIR] LOG.mcap ...
"""
import argparse
import json
import os
import sys

import jsonschema
from mcap.reader import make_reader

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))


def validator(schema):
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    return cls(schema)


def check(path, schema_dir):
    foxglove = {}
    per_topic = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        validators = {}
        n = 0
        for schema, channel, message in reader.iter_messages():
            n += 1
            per_topic[channel.topic] = per_topic.get(channel.topic, 0) + 1
            assert channel.message_encoding == "json", f"{channel.topic}: encoding {channel.message_encoding}"
            body = json.loads(message.data)
            key = schema.name
            if key not in validators:
                if key.startswith("foxglove."):
                    file = os.path.join(schema_dir, key.split(".", 1)[1] + ".json")
                    with open(file) as sf:
                        official = json.load(sf)
                    # The schema stored in the log must be Foxglove's, exactly.
                    assert json.loads(schema.data) == official, f"{key}: stored schema differs from {file}"
                    validators[key] = validator(official)
                    foxglove[key] = 0
                else:
                    assert schema.encoding == "jsonschema", f"{key}: schema encoding {schema.encoding}"
                    validators[key] = validator(json.loads(schema.data))
            validators[key].validate(body)
            if key in foxglove:
                foxglove[key] += 1
        if summary is not None and summary.statistics is not None:
            assert summary.statistics.message_count == n, f"summary says {summary.statistics.message_count}, read {n}"
    print(f"{path}: {n} messages read and valid; Foxglove channels {foxglove}; topics {per_topic}")
    return n


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--schemas", default=os.path.join(ROOT, "data", "schemas", "foxglove"))
    p.add_argument("logs", nargs="+")
    a = p.parse_args()
    for log in a.logs:
        if check(log, a.schemas) == 0:
            sys.exit(f"{log}: no messages")


if __name__ == "__main__":
    main()
