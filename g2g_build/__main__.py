from g2g_build.cli import main

main()
