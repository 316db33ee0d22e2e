"""Reads an MCAP recording with the reference `mcap` Python reader (independent
of the Rust writer) and validates every JSON message against its channel's
JSON Schema (`jsonschema`). Prints one line per topic and a summary line;
exits non-zero on the first invalid message, naming its topic, log time and
the schema error. With --foxglove-schemas DIR (a folder of Foxglove's own
JSON Schemas, `foxglove.NAME.json`, dumped from the `@foxglove/schemas`
package), every message whose schema is a Foxglove type is also validated
against Foxglove's schema of that type, not only against the one in the file.

Usage: python3 validate_mcap.py FILE.mcap [--foxglove-schemas DIR]
"""
import os
import json
import sys

import jsonschema
from mcap.reader import make_reader


def main(path, foxglove_dir=None):
    counts = {}
    validators = {}
    official = {}
    official_counts = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            if channel.message_encoding != "json":
                continue
            if schema is None or schema.encoding != "jsonschema":
                sys.exit("%s: %s has json messages without a JSON Schema" % (path, channel.topic))
            v = validators.get(channel.id)
            if v is None:
                s = json.loads(schema.data)
                jsonschema.Draft202012Validator.check_schema(s)
                v = validators[channel.id] = jsonschema.Draft202012Validator(s)
            doc = json.loads(message.data)
            errors = sorted(v.iter_errors(doc), key=lambda e: list(e.path))
            if errors:
                e = errors[0]
                sys.exit("%s: %s at log time %d: %s (at %s)" % (
                    path, channel.topic, message.log_time, e.message, "/".join(map(str, e.path))))
            if foxglove_dir is not None and schema.name.startswith("foxglove."):
                o = official.get(schema.name)
                if o is None:
                    f = os.path.join(foxglove_dir, schema.name + ".json")
                    if not os.path.exists(f):
                        sys.exit("%s: %s: %s is not a Foxglove schema (no %s)" % (
                            path, channel.topic, schema.name, f))
                    with open(f) as fh:
                        o = official[schema.name] = jsonschema.Draft202012Validator(json.load(fh))
                errors = sorted(o.iter_errors(doc), key=lambda e: list(e.path))
                if errors:
                    e = errors[0]
                    sys.exit("%s: %s at log time %d: not a valid %s by Foxglove's schema: %s (at %s)" % (
                        path, channel.topic, message.log_time, schema.name, e.message,
                        "/".join(map(str, e.path))))
                official_counts[schema.name] = official_counts.get(schema.name, 0) + 1
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    for topic in sorted(counts):
        print("%s %d" % (topic, counts[topic]))
    print("valid: %d json messages on %d topics" % (sum(counts.values()), len(counts)))
    if foxglove_dir is not None:
        print("foxglove: %d messages valid by Foxglove's own schemas (%s)" % (
            sum(official_counts.values()),
            ", ".join("%s %d" % kv for kv in sorted(official_counts.items()))))


if __name__ == "__main__":
    args = sys.argv[1:]
    foxglove = None
    if "--foxglove-schemas" in args:
        i = args.index("--foxglove-schemas")
        foxglove = args[i + 1]
        del args[i:i + 2]
    if len(args) != 1:
        sys.exit(__doc__)
    main(args[0], foxglove)
