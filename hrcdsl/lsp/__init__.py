"""The hrcdsl language server (pygls) over the checker of :mod:`hrcdsl.lang`."""
