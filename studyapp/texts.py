"""The texts a new study starts with, which the experimenter may edit in the admin. The tasks' questions and block
screens come from the task registry (stimuli/tasks.py)."""

TITLE = "How natural are these gestures?"
DESCRIPTION = ("Watch short videos of two animated figures and choose between them. About {minutes} minutes; sound "
               "required.")
CONSENT = (
    "You are invited to take part in a research study on how people perceive the body movements of "
    "animated characters. You will watch short videos (about 12 seconds each) of two identical figures "
    "gesturing to the same speech, and choose between them. It takes about {minutes} minutes. Participation is "
    "voluntary; you may stop at any time by closing the page. We store your answers and the time you took, "
    "but no name, e-mail or other identifying information; platform worker ids are kept only to pay you and "
    "are replaced by pseudonyms in any data we analyse or share.")
INSTRUCTIONS = (
    "In each trial you will see two identical figures, A on the left and B on the right, moving to the same "
    "speech. Turn your sound on. Press Play: the video plays once and cannot be paused, replayed or skipped. "
    "When it has finished, choose A or B and press Continue. The first few trials are practice. Some trials "
    "ask you to follow an instruction shown in the video: please read the screen carefully.")
