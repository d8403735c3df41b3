"""Scenarios: the schema of a scenario file (schema), the bounds the ICD and the run length set (limits),
validation errors in the bench's words (messages) and the files that ship with the bench (library)."""
