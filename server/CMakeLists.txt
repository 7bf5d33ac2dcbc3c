# server: see README.
