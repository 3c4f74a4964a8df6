"""Generators of the checked-in files derived from the protocol definition and the models.

    definition.py   load and check protocol/uktool-protocol.yaml
    codegen.py      firmware/include/uk_protocol.h and host/uktool/wire/generated.py
    specgen.py      the GENERATED tables of protocol/spec.md
    wire_vectors.py protocol/vectors/frames.json and bad_frames.json
    table_vectors.py protocol/vectors/tables/*.json
    dynamics/       host/uktool/planning/dynamics/generated/*.py, derived with sympy
    run.py          all of them: write, or list the stale files

Every generator is `outputs(root) -> {path: text}` for the source tree at `root`; nothing here
locates the tree itself. May import uktool (the codec, the trajectory format and executor).
"""
