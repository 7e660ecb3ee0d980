"""The participant's asteroid game: its wire protocol and the runner's and the game's ends of the link."""
