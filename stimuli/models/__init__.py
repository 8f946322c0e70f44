"""The thesis's blink and smile dynamics: curves, recordings, fitted models, figures."""
