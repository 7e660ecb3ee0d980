"""The experimenter's console, panel by panel: one widget a module, each drawn from plain values.

Every panel here knows how to draw itself and nothing about the run: the console
(tui/console.py) keeps the run's state and hands each panel what it shows, so a panel can be
mounted and snapshot-tested alone.
"""
