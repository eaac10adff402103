import weka.classifiers.trees.M5P;
import weka.core.Instances;
import weka.core.converters.ConverterUtils.DataSource;

/** Fits WEKA's M5P on an ARFF file with the given options and prints its predictions on another, one a line. */
public class M5PPredictions {
    public static void main(String[] args) throws Exception {
        Instances train = DataSource.read(args[0]);
        Instances test = DataSource.read(args[1]);
        train.setClassIndex(train.numAttributes() - 1);
        test.setClassIndex(test.numAttributes() - 1);
        String[] options = new String[args.length - 2];
        System.arraycopy(args, 2, options, 0, options.length);
        M5P m5p = new M5P();
        m5p.setOptions(options);
        m5p.buildClassifier(train);
        for (int i = 0; i < test.numInstances(); i++) {
            System.out.println(m5p.classifyInstance(test.instance(i)));
        }
    }
}
