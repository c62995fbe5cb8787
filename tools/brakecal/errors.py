"""One error type, rendered as the one line the tools print: `file: key: message`."""


class CalibError(Exception):
    def __init__(self, file: str, key: str, message: str):
        super().__init__(f"{file}: {key}: {message}")
        self.file = file
        self.key = key
        self.message = message

    def line(self) -> str:
        return f"{self.file}: {self.key}: {self.message}"
