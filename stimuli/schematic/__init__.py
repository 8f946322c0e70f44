"""The schematic (2-D) characters: the blink eye region and the smile heads."""
