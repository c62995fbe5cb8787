"""One error type for the CAN/LCM tools: the one line a tool prints before exiting non-zero."""


class ToolError(Exception):
    """`where: what` on one line; exit_code 2 for usage and bad input, 1 for run-time failures."""

    def __init__(self, message: str, exit_code: int = 2):
        super().__init__(message)
        self.exit_code = exit_code
