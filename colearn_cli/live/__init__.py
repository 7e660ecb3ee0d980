"""A live participant's run: its state machine, lock, safety stops, game coupling, records; the participants."""
