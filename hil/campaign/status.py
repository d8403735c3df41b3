"""A case's status in the campaign's table: it passed its scenario's criteria, failed them, or could not
be flown (`error`, with the reason)."""

PASS, FAIL, ERROR = "pass", "fail", "error"
