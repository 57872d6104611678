from cnnav.cli import main

main()
