"""The one exception type for bad user input.

The CLI turns a `BvphysError` into a single line on stderr and exit code 2;
anything else is a bug and keeps its traceback.
"""


class BvphysError(ValueError):
    """A problem with the user's input (scenario, file, flag), with the fix in the message;
    a `ValueError`, so code that catches bad values catches it too."""
