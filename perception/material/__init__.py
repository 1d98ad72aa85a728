"""Material: spectra, the material and pierceability classifier, its training and evaluation."""
