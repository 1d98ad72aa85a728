"""The ``toolsmith`` command line: argument parsing, output formatting and exit codes."""
