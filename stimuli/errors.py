"""The renderer's errors: bad input names the file, the place in it and the problem; a broken picture rule says which."""


class InputError(ValueError):
    def __init__(self, path, problem, where=None):
        self.path, self.problem, self.where = str(path), problem, where
        place = f"{self.path}, {where}" if where else self.path
        super().__init__(f"{place}: {problem}")


class RenderError(RuntimeError):
    """A rule of the picture was broken while rendering (e.g. the head entered the frame): a defect, not bad input."""
