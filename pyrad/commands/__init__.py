"""One module per pyrad command, named after the Radiance program; see pyrad/cli.py."""
