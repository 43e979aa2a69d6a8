"""Source parts of the iPkt programs. These files are read as text and travel inside iPkts."""
