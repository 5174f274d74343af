"""``python -m loadersim``: the command line, as the ``loadersim`` script runs it."""

from loadersim.cli import main

if __name__ == "__main__":
    main()
