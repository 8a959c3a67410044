"""``blade evaluate``: the whole pipeline on a held-out split (rows, networks, pipeline, report)."""
