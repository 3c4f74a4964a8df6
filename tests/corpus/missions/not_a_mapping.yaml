# Broken on purpose (tests/corpus): see docs/bad-input.md.
- robot
- path
