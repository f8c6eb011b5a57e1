"""``python -m nanorotor``: the command line (as the ``nanorotor`` script)."""

from .cli import app

app(prog_name="nanorotor")
