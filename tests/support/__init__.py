"""Helpers the tests share: the API client and files, the browser, hypothesis strategies."""
