#!/usr/bin/python3
"""Checks a medmesh model file against proto/cascade-model.schema.json and recomputes its checksum
as the schema documents it (an implementation independent of the C++ writer).
Usage: check_model_schema.py SCHEMA MODEL"""
import hashlib
import json
import sys

import jsonschema

schema_path, model_path = sys.argv[1], sys.argv[2]
with open(schema_path, encoding="utf-8") as f:
    schema = json.load(f)
with open(model_path, encoding="utf-8") as f:
    model = json.load(f)
jsonschema.Draft202012Validator.check_schema(schema)
jsonschema.Draft202012Validator(schema).validate(model)
body = {k: v for k, v in model.items() if k != "checksum"}
canonical = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
digest = "sha256:" + hashlib.sha256(canonical.encode("utf-8")).hexdigest()
if digest != model["checksum"]:
    sys.exit(f"{model_path}: checksum {model['checksum']} does not match the recomputed {digest}")
print(f"{model_path}: valid against the schema, checksum verified")
