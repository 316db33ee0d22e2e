"""Reads an MCAP recording with the reference `mcap` Python reader (independent
of the Rust writer) and validates every JSON message against its channel's
JSON Schema (`jsonschema`). Prints one line per topic and a summary line;
exits non-zero on the first invalid message, naming its topic, log time and
the schema error.

Usage: python3 validate_mcap.py FILE.mcap
"""
import json
import sys

import jsonschema
from mcap.reader import make_reader


def main(path):
    counts = {}
    validators = {}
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
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    for topic in sorted(counts):
        print("%s %d" % (topic, counts[topic]))
    print("valid: %d json messages on %d topics" % (sum(counts.values()), len(counts)))


if __name__ == "__main__":
    main(sys.argv[1])
