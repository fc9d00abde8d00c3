"""The command line's argument parser: a bad option is a one-line UserError (exit 2), not
argparse's usage text and exit status."""

import argparse

from tisph.base.errors import UserError


class Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UserError(f"{message} (see `python -m tisph --help`)")
