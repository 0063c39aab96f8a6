"""The database: SQLAlchemy 2 models and the engine/session helpers. Files live in the data dir."""
