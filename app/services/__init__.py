"""Use cases over the database and the data dir: keyword-only functions, one per thing a user does."""
