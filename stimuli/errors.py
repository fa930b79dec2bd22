"""The one exception bad input raises: it names the file, the place in it, and the problem."""


class InputError(ValueError):
    def __init__(self, path, problem, where=None):
        self.path, self.problem, self.where = str(path), problem, where
        place = f"{self.path}, {where}" if where else self.path
        super().__init__(f"{place}: {problem}")
