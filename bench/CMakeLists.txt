# bench: see README.
