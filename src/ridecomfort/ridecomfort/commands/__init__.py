"""The ``ridecomfort`` verbs, one module each (``register(subparsers)`` adds the verb's parser;
its handler is a thin call into the libraries)."""
