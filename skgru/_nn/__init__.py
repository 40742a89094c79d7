"""torch modules and loops behind the estimators; nothing here imports scikit-learn."""
