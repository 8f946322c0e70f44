"""Crowdsourcing panels: the URL protocols of Prolific and MTurk-style panels, a client of
Prolific's API and what perceptlab asks of it."""
