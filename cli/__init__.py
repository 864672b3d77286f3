"""The command line of a walk, `python -m walking` (`cli.walk`), with its helper
processes (`cli.helpers`) and the flags it shares with the stability map's command
(`cli.flags`). A front end: it stands on the method (`walking`) and on what draws it
(`view`), and nothing below imports it.
"""
