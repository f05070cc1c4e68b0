"""The task language front end: grammar, AST, checker, compiler."""
