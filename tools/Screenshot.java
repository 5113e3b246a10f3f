// Save the whole X screen as a PNG (for docs: lcm-spy under Xvfb, where no
// screenshot tool of its own is installed). Usage: java Screenshot OUT.png
import java.awt.Rectangle;
import java.awt.Robot;
import java.awt.Toolkit;
import java.io.File;
import javax.imageio.ImageIO;

public class Screenshot {
    public static void main(String[] args) throws Exception {
        if (args.length != 1) {
            System.err.println("usage: java Screenshot OUT.png");
            System.exit(2);
        }
        Rectangle screen = new Rectangle(Toolkit.getDefaultToolkit().getScreenSize());
        if (!ImageIO.write(new Robot().createScreenCapture(screen), "png", new File(args[0]))) {
            System.err.println("Screenshot: no PNG writer");
            System.exit(1);
        }
    }
}
