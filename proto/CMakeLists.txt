# proto: see README.
