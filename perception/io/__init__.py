"""File formats of perception: PLY clouds, PCL's ESF CSV and the authors' score tables."""
